"""Table II side by side: the printed coefficients and poles against the computed ones.

A printed coefficient is a *numerical zero* when its magnitude is at most ``NUMERICAL_ZERO``
(1e-6) times the largest coefficient of its polynomial: the paper prints round-off such as
3.797e-10 next to 3.62e4. Relative deviations of numerical zeros are meaningless and are not
judged; every other coefficient is judged against the tolerance ``TOLERANCE`` (5 %).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from ..analysis.describe import describe
from ..controllers import ControllerSpec

__all__ = ["NUMERICAL_ZERO", "TOLERANCE", "Comparison", "compare"]

NUMERICAL_ZERO = 1e-6
TOLERANCE = 0.05


@dataclass
class Comparison:
    """One printed controller against its computed counterpart.

    Attributes
    ----------
    printed, computed : str
        The printed file's name and the computed controller's key (``"dpp:4"``).
    available : bool
        False when the computed controller does not exist (``reason`` says why).
    rows : list of dict
        Per coefficient: ``poly`` ("num"/"den"), ``power``, ``printed``, ``computed``,
        ``rel_dev`` (None for numerical zeros), ``numerical_zero``, ``within_tolerance``.
    poles : list of dict
        ``printed``, ``computed`` (matched by least total distance), ``rel_dev`` (``|dp| /
        max(|p|, 1)``).
    max_rel_dev : float or None
        Largest relative deviation over the judged coefficients.
    all_within : bool or None
        Whether every judged coefficient is within ``TOLERANCE``.
    max_rel_dev_num, max_rel_dev_den : float or None
        The same per polynomial.
    """

    printed: str
    computed: str
    available: bool
    reason: str | None
    rows: list[dict[str, Any]]
    poles: list[dict[str, Any]]
    max_rel_dev: float | None
    all_within: bool | None
    max_rel_dev_num: float | None = None
    max_rel_dev_den: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly dict."""
        return dict(self.__dict__)


def _align(coeffs: np.ndarray, length: int) -> np.ndarray:
    c = np.asarray(coeffs, dtype=float)
    return np.concatenate([np.zeros(length - c.size), c]) if c.size < length else c


def _printed_tf(spec: ControllerSpec) -> tuple[np.ndarray, np.ndarray]:
    if spec.form == "transfer_function":
        num = np.asarray(spec.data["num"], dtype=float)
        den = np.asarray(spec.data["den"], dtype=float)
        lead = np.trim_zeros(den, "f")[0]
        return num / lead, den / lead
    d = describe(spec.system)
    return d.num, d.den


def compare(
    spec: ControllerSpec, computed: Any, computed_key: str, reason: str | None
) -> Comparison:
    """Compare a printed controller file with a computed system (or None, with ``reason``)."""
    p_num, p_den = _printed_tf(spec)
    printed_poles = spec.printed_poles()
    if computed is None:
        rows = [
            {
                "poly": name,
                "power": len(poly) - 1 - i,
                "printed": float(c),
                "computed": None,
                "rel_dev": None,
                "numerical_zero": None,
                "within_tolerance": None,
            }
            for name, poly in (("num", p_num), ("den", p_den))
            for i, c in enumerate(poly)
        ]
        poles = [{"printed": complex(p), "computed": None, "rel_dev": None} for p in printed_poles]
        return Comparison(spec.name, computed_key, False, reason, rows, poles, None, None)
    d = describe(computed)
    rows: list[dict[str, Any]] = []
    judged: list[float] = []
    for name, pp, cc in (("num", p_num, d.num), ("den", p_den, d.den)):
        n = max(pp.size, cc.size)
        pp, cc = _align(pp, n), _align(cc, n)
        scale = float(np.max(np.abs(pp))) or 1.0
        for i in range(n):
            numerical_zero = abs(pp[i]) <= NUMERICAL_ZERO * scale
            rel = None if numerical_zero else abs(cc[i] - pp[i]) / abs(pp[i])
            if rel is not None:
                judged.append(rel)
            rows.append(
                {
                    "poly": name,
                    "power": n - 1 - i,
                    "printed": float(pp[i]),
                    "computed": float(cc[i]),
                    "rel_dev": rel,
                    "numerical_zero": bool(numerical_zero),
                    "within_tolerance": None if rel is None else bool(rel <= TOLERANCE),
                }
            )
    cp = np.asarray(d.poles, dtype=complex)
    poles: list[dict[str, Any]] = []
    if cp.size == printed_poles.size and cp.size:
        cost = np.abs(printed_poles[:, None] - cp[None, :])
        r_idx, c_idx = scipy.optimize.linear_sum_assignment(cost)
        for i, j in sorted(zip(r_idx, c_idx, strict=True), key=lambda t: printed_poles[t[0]].real):
            p, q = complex(printed_poles[i]), complex(cp[j])
            poles.append({"printed": p, "computed": q, "rel_dev": abs(q - p) / max(abs(p), 1.0)})
    else:
        poles = [{"printed": complex(p), "computed": None, "rel_dev": None} for p in printed_poles]
        poles += [{"printed": None, "computed": complex(q), "rel_dev": None} for q in cp]
    max_rel = max(judged) if judged else None

    def worst(poly: str) -> float | None:
        devs = [r["rel_dev"] for r in rows if r["poly"] == poly and r["rel_dev"] is not None]
        return max(devs) if devs else None

    return Comparison(
        spec.name,
        computed_key,
        True,
        None,
        rows,
        poles,
        max_rel,
        None if max_rel is None else bool(max_rel <= TOLERANCE),
        worst("num"),
        worst("den"),
    )
