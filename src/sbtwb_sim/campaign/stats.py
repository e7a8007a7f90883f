"""The statistics of a campaign report: outcome probabilities, quantiles, what matters most.

- **Wilson score interval** (Wilson 1927) for a proportion ``k / n`` at confidence ``1 - alpha``,
  ``z = Phi^-1(1 - alpha/2)``::

      centre = (p + z^2 / 2n) / (1 + z^2 / n),
      half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / 4n^2),   p = k / n

  It stays inside [0, 1] and is sensible at k = 0 and k = n, unlike the normal approximation.
- **Importance by Spearman's rank correlation** between each sampled parameter and a figure:
  the failure indicator (1 for ``fell`` or ``diverged``) when some runs failed and some did
  not, else the maximum tilt. Rank correlation measures a monotone association whatever the
  parameter's scale or distribution; its sign tells the direction. A push of either sign
  matters by its size, which no monotone measure of the value sees, so each parameter is also
  correlated in the form ``|x - median(x)|`` (its distance from the middle of its range) and
  keeps the form with the larger ``|rho|`` (``form``: ``"value"`` or
  ``"distance_from_median"``). Parameters are ranked by ``|rho|``; a non-numeric or constant
  parameter has no rho.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.stats import norm, spearmanr

__all__ = ["FAILURES", "importance", "quantiles", "wilson_interval"]

#: Outcomes that count as a failure.
FAILURES = ("fell", "diverged")
#: The quantiles reported for each figure.
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    k : int
        Successes, ``0 <= k <= n``.
    n : int
        Trials, ``n >= 1``.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    (low, high) : tuple of float
        The interval, inside [0, 1].
    """
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k = {k}, n = {n}")
    z = float(norm.ppf(0.5 + confidence / 2))
    p = k / n
    z2n = z * z / n
    centre = (p + z2n / 2) / (1 + z2n)
    half = z / (1 + z2n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def quantiles(values: Sequence[float | None]) -> dict[str, float | None]:
    """The 5, 25, 50, 75, 95 % quantiles of the finite values (None when there are none)."""
    x = np.array([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    out: dict[str, float | None] = {}
    for q in QUANTILES:
        out[f"q{round(100 * q):02d}"] = float(np.quantile(x, q)) if x.size else None
    out["count"] = int(x.size)
    return out


def _numeric(values: Sequence[Any]) -> np.ndarray | None:
    if not values or any(isinstance(v, bool | str) or v is None for v in values):
        return None
    x = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(x)) or np.ptp(x) == 0:
        return None
    return x


def importance(
    parameters: dict[str, Sequence[Any]], outcomes: Sequence[str], max_tilt: Sequence[float]
) -> dict[str, Any]:
    """Rank the parameters by ``|rho|``, Spearman's rank correlation with the target figure.

    Parameters
    ----------
    parameters : dict
        The sampled values, one sequence per key (same length as ``outcomes``).
    outcomes : sequence of str
        The outcome of each run.
    max_tilt : sequence of float
        The maximum |theta| of each run [deg].

    Returns
    -------
    dict
        ``target`` (``"failure"`` or ``"max_abs_tilt_deg"``) and ``ranking``: a list of
        ``{"key", "rho", "p_value", "form"}``, largest ``|rho|`` first (keys without rho
        last, with rho None).
    """
    fail = np.array([o in FAILURES for o in outcomes], dtype=float)
    if 0 < fail.sum() < fail.size:
        target, y = "failure", fail
    else:
        target, y = "max_abs_tilt_deg", np.asarray(max_tilt, dtype=float)
    ranked, rest = [], []
    for key, values in parameters.items():
        x = _numeric(values)
        if x is None or np.ptp(y) == 0 or not np.all(np.isfinite(y)):
            rest.append({"key": key, "rho": None, "p_value": None})
            continue
        entry: dict[str, Any] = {}
        for form, values_of in (("value", x), ("distance_from_median", np.abs(x - np.median(x)))):
            if np.ptp(values_of) == 0:  # a constant column has no rank correlation
                continue
            result = spearmanr(values_of, y)
            rho, p = float(result.statistic), float(result.pvalue)
            if math.isfinite(rho) and (not entry or abs(rho) > abs(entry["rho"])):
                entry = {"key": key, "rho": rho, "p_value": p, "form": form}
        if not entry:
            rest.append({"key": key, "rho": None, "p_value": None})
            continue
        ranked.append(entry)
    ranked.sort(key=lambda r: -abs(r["rho"]))
    return {"target": target, "ranking": ranked + rest}
