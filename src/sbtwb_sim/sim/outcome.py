"""How a run is judged: the outcome rules and the settling time.

``balanced``
    theta never passed the fall limit, and ``|theta| <= settle_band_deg`` over the whole final
    ``settle_hold_s`` of the run (every sample with ``t >= t_end - settle_hold_s``).
``upright``
    theta never passed the fall limit, but the final stretch left the band.
``fell``
    ``|theta| > fall_limit_deg`` at a loop sample; the run stops at that sample.
``diverged``
    A non-finite state, or a MuJoCo instability warning (``mjWARN_BADQACC``, ``BADQVEL``,
    ``BADQPOS``, ``BADCTRL``); the run stops there.

Settling time (the 2 % rule w.r.t. the peak): with ``peak = max |theta|`` over the run (t = 0
included, so for an initial-tilt run at least ``|theta0|``), the settling time is the first sample
time after which ``|theta| <= 0.02 peak`` for the rest of the run. It is ``None`` when the last
sample is outside that band, when the run fell or diverged, or when theta is identically zero.
For the paper's initial-tilt test, whose peak is theta0, this is the 2 % settling time of
:mod:`sbtwb_sim.analysis.response`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SETTLING_FRACTION", "classify", "settle_entry_time", "settling_time"]

SETTLING_FRACTION = 0.02
"""The settling band as a fraction of the peak |theta| (2 %)."""


def _entry(time_s: np.ndarray, inside: np.ndarray) -> float | None:
    """First time after which ``inside`` holds to the end; None if the last sample is outside."""
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(time_s[0] if outside.size == 0 else time_s[outside[-1] + 1])


def settling_time(time_s: np.ndarray, tilt_rad: np.ndarray) -> float | None:
    """The 2 % settling time w.r.t. the peak |theta| [s] (see the module docstring)."""
    a = np.abs(np.asarray(tilt_rad, dtype=float))
    if a.size == 0 or not np.all(np.isfinite(a)):
        return None
    peak = float(a.max())
    if peak == 0.0:
        return None
    return _entry(np.asarray(time_s), a <= SETTLING_FRACTION * peak)


def settle_entry_time(time_s: np.ndarray, tilt_rad: np.ndarray, band_rad: float) -> float | None:
    """When theta entered ``+-band_rad`` for good [s]; None if the last sample is outside."""
    a = np.abs(np.asarray(tilt_rad, dtype=float))
    return _entry(np.asarray(time_s), a <= band_rad)


def classify(
    time_s: np.ndarray,
    tilt_rad: np.ndarray,
    *,
    fell: bool,
    diverged: bool,
    band_rad: float,
    hold_s: float,
) -> str:
    """The outcome of a run (see the module docstring).

    Parameters
    ----------
    time_s, tilt_rad : ndarray
        The recorded samples [s], [rad].
    fell, diverged : bool
        Whether the loop stopped on a fall or on a divergence (divergence wins).
    band_rad : float
        The settle band [rad].
    hold_s : float
        The final stretch that must stay in the band [s].
    """
    if diverged:
        return "diverged"
    if fell:
        return "fell"
    t = np.asarray(time_s)
    a = np.abs(np.asarray(tilt_rad, dtype=float))
    if t.size == 0:
        return "upright"
    tail = t >= t[-1] - hold_s - 1e-12
    return "balanced" if bool(np.all(a[tail] <= band_rad)) else "upright"
