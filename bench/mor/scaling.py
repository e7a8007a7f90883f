"""How the reduction time grows with n: random stable systems and FOM-like systems, n = 50..2000."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import control
import numpy as np
import slycot

from .methods import run_nearest
from .models import fom, random_stable

__all__ = [
    "BASELINE",
    "DEFAULT_SIZES",
    "FAMILIES",
    "fit_exponent",
    "run_scaling",
    "slycot_bt",
]

DEFAULT_SIZES = (50, 100, 200, 500, 1000, 2000)
FAMILIES = ("random", "fom-like")
#: The raw SLICOT balanced truncation (AB09AD through slycot) timed alongside as the baseline.
BASELINE = "slycot-ab09ad"
#: The reduced order of the scaling runs.
SCALING_ORDER = 10
#: Points with n below this are left out of the fit (fixed overheads dominate there).
FIT_FROM = 200
#: Above this size only these methods are timed (the n = 2000 runs are kept few).
BIG_N = 1000
BIG_METHODS = (BASELINE, "dpp", "balanced")


def slycot_bt(sys: control.StateSpace, order: int) -> control.StateSpace:
    """Plain balanced truncation of a stable system: SLICOT AB09AD (square-root, balancing)."""
    n, m, p = int(sys.nstates), int(sys.ninputs), int(sys.noutputs)
    a = np.array(sys.A, dtype=float, order="F")
    b = np.array(sys.B, dtype=float, order="F")
    c = np.array(sys.C, dtype=float, order="F")
    nr, ar, br, cr, _ = slycot.ab09ad("C", "B", "N", n, m, p, a, b, c, nr=order)
    return control.ss(ar[:nr, :nr], br[:nr, :], cr[:, :nr], np.asarray(sys.D))


def _family(name: str, n: int) -> control.StateSpace:
    return random_stable(n, seed=n).system if name == "random" else fom(n).system


def _time_once(sys: control.StateSpace, method: str) -> float:
    if method == BASELINE:
        start = time.perf_counter()
        slycot_bt(sys, SCALING_ORDER)
        return time.perf_counter() - start
    return run_nearest(sys, SCALING_ORDER, method).seconds


def run_scaling(
    methods: Sequence[str],
    sizes: Sequence[int] = DEFAULT_SIZES,
    families: Sequence[str] = FAMILIES,
    max_predicted: float = 90.0,
    log: Callable[[str], None] = print,
) -> list[dict[str, Any]]:
    """Time every method (and the AB09AD baseline) at every size, order 10.

    Sizes below 500 take the best of three runs, larger ones a single run. Above ``BIG_N`` only
    ``BIG_METHODS`` run, to keep the largest runs few. A method whose time at
    the next size, extrapolated as n^3 from its last time, would pass ``max_predicted`` seconds is
    skipped there (recorded with ``seconds`` None and ``skipped`` giving the prediction).

    Returns
    -------
    list of dict
        ``{"family", "n", "method", "seconds", "skipped"}``.
    """
    records: list[dict[str, Any]] = []
    all_methods = [BASELINE, *methods]
    for family in families:
        last: dict[str, tuple[int, float]] = {}
        for n in sizes:
            sys = _family(family, n)
            line = []
            for method in all_methods:
                record = {"family": family, "n": n, "method": method, "seconds": None}
                record["skipped"] = None
                if n > BIG_N and method not in BIG_METHODS:
                    record["skipped"] = f"only {', '.join(BIG_METHODS)} above n = {BIG_N}"
                    records.append(record)
                    continue
                if method in last:
                    n0, t0 = last[method]
                    predicted = t0 * (n / n0) ** 3
                    if predicted > max_predicted:
                        record["skipped"] = f"predicted {predicted:.0f} s"
                        records.append(record)
                        line.append(f"{method} skipped")
                        continue
                try:
                    repeats = 3 if n < 500 else 1
                    seconds = min(_time_once(sys, method) for _ in range(repeats))
                except Exception as exc:
                    record["skipped"] = f"failed: {type(exc).__name__}: {exc}"
                    records.append(record)
                    line.append(f"{method} failed")
                    continue
                record["seconds"] = seconds
                last[method] = (n, seconds)
                records.append(record)
                line.append(f"{method} {seconds:.3f}s")
            log(f"  scaling {family} n={n}: " + ", ".join(line))
    return records


def fit_exponent(points: Sequence[tuple[int, float]], fit_from: int = FIT_FROM) -> float | None:
    """The least-squares slope of log(seconds) against log(n), over the points with n >= fit_from.

    Returns None with fewer than two such points.
    """
    pts = [(n, t) for n, t in points if n >= fit_from and t is not None and t > 0]
    if len(pts) < 2:
        return None
    x = np.log([p[0] for p in pts])
    y = np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])
