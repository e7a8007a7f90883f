"""The speeds that bound a bicycle's self-stable band, for any source of eigenvalues.

The *weave speed* is where the weave pair (the oscillatory lean-steer mode) crosses into the left
half plane as the speed rises; the *capsize speed* is where the capsize mode (the slow real
lean-into-the-fall mode) crosses into the right half plane. Both are found the same way, for the
benchmark's own eigenvalues and for a MuJoCo model's linearisation alike:

1. the *indicator* of the mode is evaluated on a grid of speeds: for the weave, the largest real
   part of the oscillatory eigenvalues (``|Im| > IMAG_TOL max(|lambda|, 1)``); for the capsize,
   the largest real part of the real ones (below the speed where the weave pair turns complex the
   two real weave roots dominate it, so a crossing there runs the other way and is not taken);
2. the first pair of neighbouring grid speeds where the indicator changes sign in the mode's
   direction (weave: + to -, capsize: - to +) brackets the root;
3. :func:`scipy.optimize.brentq` refines it inside that bracket.

No crossing inside the grid gives None; so does a bracket inside which the mode stops being of its
kind (the indicator undefined at a trial speed).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Mapping
from typing import Literal

import numpy as np
from scipy.optimize import brentq

__all__ = ["IMAG_TOL", "MODES", "Mode", "crossing_speed", "indicator"]

Mode = Literal["weave", "capsize"]
MODES: tuple[str, ...] = ("weave", "capsize")

IMAG_TOL = 1e-9
"""Relative imaginary part above which an eigenvalue counts as oscillatory [-]."""


class _Undefined(Exception):
    """The indicator has no eigenvalue of its kind at a trial speed."""


def indicator(eigs: Iterable[complex], mode: Mode) -> float:
    """The mode's indicator: the largest real part of the oscillatory (weave) or the real
    (capsize) eigenvalues [1/s]; NaN when there is none of that kind."""
    values = np.asarray(list(eigs), dtype=complex)
    oscillatory = np.abs(values.imag) > IMAG_TOL * np.maximum(np.abs(values), 1.0)
    chosen = values[oscillatory] if mode == "weave" else values[~oscillatory]
    return float(np.max(chosen.real)) if chosen.size else math.nan


def _brackets(mode: Mode, speeds: list[float], values: list[float]) -> tuple[float, float] | None:
    """The first neighbouring pair of speeds whose indicators change sign in the mode's
    direction."""
    pairs = list(zip(speeds, values, strict=True))
    for (v0, f0), (v1, f1) in itertools.pairwise(pairs):
        if not (math.isfinite(f0) and math.isfinite(f1)):
            continue
        if (mode == "weave" and f0 > 0.0 >= f1) or (mode == "capsize" and f0 < 0.0 <= f1):
            return v0, v1
    return None


def crossing_speed(
    eigenvalues_at: Callable[[float], Iterable[complex]],
    mode: Mode,
    speeds: Iterable[float],
    *,
    xtol: float = 1e-13,
    known: Mapping[float, Iterable[complex]] | None = None,
) -> float | None:
    """The speed where the mode's eigenvalue crosses the imaginary axis [m/s].

    Parameters
    ----------
    eigenvalues_at : callable
        ``eigenvalues_at(v)``: the eigenvalues at forward speed ``v`` [m/s], in 1/s.
    mode : {"weave", "capsize"}
        Which crossing (see the module's description).
    speeds : iterable of float
        The grid that brackets the root [m/s], sorted ascending; its ends bound the search.
    xtol : float
        Brent's absolute tolerance on the speed [m/s].
    known : mapping speed -> eigenvalues, optional
        Eigenvalues already computed at some grid speeds (not computed again).

    Returns
    -------
    float or None
        The speed [m/s]; None when the grid holds no crossing of that direction, or the mode
        changes its kind inside the bracket.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, not {mode!r}")
    known = dict(known or {})
    grid = [float(v) for v in speeds]
    values = [indicator(known[v] if v in known else eigenvalues_at(v), mode) for v in grid]
    bracket = _brackets(mode, grid, values)
    if bracket is None:
        return None
    lo, hi = bracket
    if values[grid.index(hi)] == 0.0:
        return hi

    def f(v: float) -> float:
        value = indicator(eigenvalues_at(v), mode)
        if not math.isfinite(value):
            raise _Undefined
        return value

    try:
        return float(brentq(f, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=200))
    except _Undefined:
        return None
