"""How a run is judged: the outcome rules, the one settling criterion and the drift criterion.

``balanced``
    theta never passed the fall limit, it settled (below), and the flywheel does not drift.
``drifting``
    theta is balanced (it settled), but the flywheel's speed trends towards the back-EMF limit
    (the drift criterion below): the bike is held now and will be lost when the motor can no
    longer produce torque.
``upright``
    theta never passed the fall limit, but it did not settle.
``fell``
    ``|theta| > fall_limit_deg`` at a loop sample; the run stops at that sample.
``diverged``
    A non-finite state, or a MuJoCo instability warning (``mjWARN_BADQACC``, ``BADQVEL``,
    ``BADQPOS``, ``BADCTRL``); the run stops there.

**The settling criterion** (one, used by the outcome, the tables, the JSON, the events and the
recordings): the run *settled at* ``t_s``, the first sample time from which ``|theta| <=
settle_band_deg`` holds at every sample to the end of the run, provided that final stretch covers
every sample of the last ``settle_hold_s`` (every ``t_k >= t_end - settle_hold_s``). It is
None when the run did not settle (the last sample outside the band, a stretch shorter than the
hold, a fall or a divergence). So "balanced" and a settling time always come together.

``settling_time_s`` counts from the last disturbance (:func:`since_last_disturbance`): ``t_s -
t_d``, ``t_d`` the time of the run's last :data:`DISTURBANCES` event (the sample a push starts
at, a wind starts or stops at, a payload goes on or off at) or 0 without one, and 0 when theta
was already inside the band for good at ``t_d`` (``t_s <= t_d``: the disturbance did not take it
out). The outcome rests on ``t_s`` alone.

**The drift criterion** (a settled run, finite supply): the flywheel's speed relative to the
frame, phi_dot, is fitted by a straight line (least squares) over the last half of the run
(:data:`DRIFT_FIT_FRACTION`, at least :data:`DRIFT_MIN_SAMPLES` samples); the line's value at the
end is ``w_e`` and its slope ``s``. The run is ``drifting`` when the speed is moving away from
zero at the end (``s w_e >= 0``, ``s != 0``, and ``s w_m > 0`` for the mean measured speed
``w_m`` over the last tenth of the fit, so that a speed still decaying towards zero, whose
fitted line can end past zero, is not drifting) and the line reaches the back-EMF limit
``w_max = supply_v / (a K)`` (where the whole supply is spent on the back-EMF and no torque is
left in the direction of the drift; with a current limit the same speed) within
:data:`DRIFT_HORIZON_S` after the end of the run: ``(w_max - |w_e|) / |s| <= DRIFT_HORIZON_S``.
That time is reported as ``drift_time_to_limit_s`` (None when the speed is not moving towards the
limit). A constant gyro bias b seen by a tilt-only controller is the typical cause: the filter
holds the frame at ``theta = -tau b`` off vertical (tau the complementary filter's time constant),
and holding it there takes a steady torque ``B_ g theta``, i.e. a steady flywheel acceleration
``B_ g tau |b| / I2``. With an unlimited supply there is no limit and no drift.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "DISTURBANCES",
    "DRIFT_FIT_FRACTION",
    "DRIFT_HORIZON_S",
    "DRIFT_MIN_SAMPLES",
    "classify",
    "drift",
    "settling_time",
    "since_last_disturbance",
]

DISTURBANCES: tuple[str, ...] = ("push", "wind_on", "wind_off", "load_on", "load_off")
"""The event kinds a settling time counts from (the schedule's, :mod:`sbtwb_sim.task.schedule`)."""

DRIFT_HORIZON_S = 3600.0
"""How far ahead the flywheel's speed trend is extrapolated [s]: one hour of riding."""

DRIFT_FIT_FRACTION = 0.5
"""The share of the run, at its end, over which the speed trend is fitted."""

DRIFT_MIN_SAMPLES = 10
"""Fewer samples in the fit window: no drift judgement."""


def _entry(time_s: np.ndarray, inside: np.ndarray) -> float | None:
    """First time after which ``inside`` holds to the end; None if the last sample is outside."""
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(time_s[0] if outside.size == 0 else time_s[outside[-1] + 1])


def settling_time(
    time_s: np.ndarray, tilt_rad: np.ndarray, *, band_rad: float, hold_s: float
) -> float | None:
    """The settling time of the one criterion (module docstring) [s], or None.

    Parameters
    ----------
    time_s, tilt_rad : ndarray
        The recorded samples [s], [rad].
    band_rad : float
        The settle band [rad] (``settle_band_deg``).
    hold_s : float
        The final stretch that must stay inside [s] (``settle_hold_s``).
    """
    t = np.asarray(time_s, dtype=float)
    a = np.abs(np.asarray(tilt_rad, dtype=float))
    if t.size == 0 or not np.all(np.isfinite(a)) or t[-1] - t[0] < hold_s - 1e-12:
        return None  # nothing, a non-finite tilt, or a record shorter than the hold
    entry = _entry(t, a <= band_rad)
    first_held = t[np.searchsorted(t, t[-1] - hold_s - 1e-12)]  # first sample of the hold
    if entry is None or entry > first_held:
        return None
    return entry


def since_last_disturbance(
    settled_at_s: float, disturbance_times_s: Sequence[float], period_s: float
) -> float:
    """The settling time counted from the last disturbance (module docstring) [s].

    Parameters
    ----------
    settled_at_s : float
        When theta entered the band for good, ``t_s`` of :func:`settling_time` [s].
    disturbance_times_s : sequence of float
        The times of the run's disturbance events [s] (none: counted from t = 0).
    period_s : float
        The loop period [s]: both times are samples, so the difference is a whole number of
        periods (``k T``, as the sample times are).

    Returns
    -------
    float
        ``max(0, t_s - t_d)`` with ``t_d`` the latest of them (0 without any).
    """
    last = max(disturbance_times_s, default=0.0)
    if settled_at_s <= last:
        return 0.0
    return round((settled_at_s - last) / period_s) * period_s


def drift(
    time_s: np.ndarray, wheel_speed_rad_s: np.ndarray, limit_rad_s: float
) -> tuple[float | None, float | None]:
    """The flywheel's drift towards the back-EMF limit (module docstring).

    Parameters
    ----------
    time_s : ndarray
        Sample times [s].
    wheel_speed_rad_s : ndarray
        phi_dot [rad/s].
    limit_rad_s : float
        The back-EMF limit ``supply_v / (a K)`` [rad/s] (inf: no limit).

    Returns
    -------
    time_to_limit_s : float or None
        When the fitted line reaches the limit, counted from the end of the run [s]; None when
        the speed is not moving away from zero, there is no limit or too few samples.
    slope_rad_s2 : float or None
        The fitted slope [rad/s^2] (None with too few samples).
    """
    t = np.asarray(time_s, dtype=float)
    w = np.asarray(wheel_speed_rad_s, dtype=float)
    if t.size == 0:
        return None, None
    tail = t >= t[-1] - DRIFT_FIT_FRACTION * (t[-1] - t[0]) - 1e-12
    if np.count_nonzero(tail) < DRIFT_MIN_SAMPLES or not np.all(np.isfinite(w[tail])):
        return None, None
    tt = t[tail] - t[-1]
    ww = w[tail]
    tc = tt - tt.mean()
    slope = float(np.dot(tc, ww - ww.mean()) / np.dot(tc, tc))
    end = float(ww.mean() - slope * tt.mean())  # the line's value at t_end
    # the speed measured at the end: the last tenth of the fit (a line fitted to a speed that is
    # still decaying towards zero can end on the other side of zero; the measured speed cannot)
    last = float(np.mean(ww[-max(DRIFT_MIN_SAMPLES, ww.size // 10) :]))
    if not math.isfinite(limit_rad_s) or slope == 0.0 or slope * end < 0.0 or slope * last <= 0.0:
        return None, slope
    return max(0.0, (limit_rad_s - abs(end)) / abs(slope)), slope


def classify(
    time_s: np.ndarray,
    tilt_rad: np.ndarray,
    *,
    fell: bool,
    diverged: bool,
    band_rad: float,
    hold_s: float,
    time_to_limit_s: float | None = None,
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
    time_to_limit_s : float or None
        The flywheel's time to the back-EMF limit (:func:`drift`); at most
        :data:`DRIFT_HORIZON_S` makes a settled run ``drifting``.
    """
    if diverged:
        return "diverged"
    if fell:
        return "fell"
    if settling_time(time_s, tilt_rad, band_rad=band_rad, hold_s=hold_s) is None:
        return "upright"
    if time_to_limit_s is not None and time_to_limit_s <= DRIFT_HORIZON_S:
        return "drifting"
    return "balanced"
