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

**The drift criterion** (a settled run, finite supply): a drift is a flywheel acceleration that
*persists*. Physically it is a steady motor torque: the frame held at a small tilt off vertical
takes a steady torque ``B_ g theta`` from the motor, which accelerates the flywheel at ``B_ g
theta / I2`` until the speed reaches the back-EMF limit ``w_max = supply_v / (a K)`` (where the
whole supply is spent on the back-EMF and no torque is left in the direction of the drift; with a
current limit the same speed). A speed still settling towards a constant, zero or not, has an
acceleration that decays instead. The window is the last half of the run
(:data:`DRIFT_FIT_FRACTION`), split into an early and a late half; the flywheel's speed relative
to the frame, phi_dot, is fitted by a straight line (least squares) over each, with slopes
``s_e`` and ``s_l`` (each fit at least :data:`DRIFT_MIN_SAMPLES` samples). The run is
``drifting`` when all of these hold:

- the acceleration is significant against the speed's noise in each half: the speed change it
  makes over the half, ``|s| D`` (``D`` the half's duration), exceeds :data:`DRIFT_SIGNIFICANCE`
  times the standard deviation of that fit's residuals (the noise the sensors leave on the speed
  is filtered by the loop, hence correlated and slow, so a standard error of the slope would
  understate it; the threshold is wide for that reason);
- it persists: ``s_e s_l > 0`` and ``|s_l| >= DRIFT_PERSISTENCE |s_e|`` (a transient that decays
  with time constant tau keeps ``exp(-D_l / tau)`` of its acceleration over the late half; a
  steady torque keeps all of it);
- it moves the speed away from zero: ``s_l w_e > 0`` for the late line's value at the end,
  ``w_e``, and ``s_l w_m > 0`` for the mean measured speed ``w_m`` over the last tenth of the
  late half;
- at that acceleration the speed reaches the limit within :data:`DRIFT_HORIZON_S`:
  ``(w_max - |w_e|) / |s_l| <= DRIFT_HORIZON_S``.

That time is reported as ``drift_time_to_limit_s`` (None when the acceleration does not persist
or does not move the speed towards the limit) and ``s_l`` as the trend. A constant gyro bias b
seen by a tilt-only controller is the typical cause: the filter holds the frame at ``theta = -tau
b`` off vertical (tau the complementary filter's time constant), i.e. a steady flywheel
acceleration ``B_ g tau |b| / I2``. With an unlimited supply there is no limit and no drift.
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
    "DRIFT_PERSISTENCE",
    "DRIFT_SIGNIFICANCE",
    "classify",
    "drift",
    "settling_time",
    "since_last_disturbance",
]

DISTURBANCES: tuple[str, ...] = ("push", "wind_on", "wind_off", "load_on", "load_off")
"""The event kinds a settling time counts from (the schedule's, :mod:`sbtwb_sim.task.schedule`)."""

DRIFT_HORIZON_S = 3600.0
"""A persistent acceleration that reaches the back-EMF limit later than this is ignored [s]."""

DRIFT_FIT_FRACTION = 0.5
"""The share of the run, at its end, that is judged (its early and late halves are fitted)."""

DRIFT_MIN_SAMPLES = 10
"""Fewer samples in either half of the window: no drift judgement."""

DRIFT_SIGNIFICANCE = 5.0
"""Each half's speed change must exceed this many of its residual standard deviations."""

DRIFT_PERSISTENCE = 0.5
"""The late half's acceleration must keep at least this share of the early half's."""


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


def _line(t: np.ndarray, w: np.ndarray) -> tuple[float, float, float]:
    """Least-squares line of ``w`` over ``t``: slope, value at ``t[-1]``, residual std."""
    tc = t - t.mean()
    slope = float(np.dot(tc, w - w.mean()) / np.dot(tc, tc))
    end = float(w.mean() + slope * (t[-1] - t.mean()))
    noise = float(np.std(w - w.mean() - slope * tc))
    return slope, end, noise


def drift(
    time_s: np.ndarray, wheel_speed_rad_s: np.ndarray, limit_rad_s: float
) -> tuple[float | None, float | None]:
    """The flywheel's persistent acceleration towards the back-EMF limit (module docstring).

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
        When the late half's line reaches the limit, counted from the end of the run [s]; None
        when the acceleration is not significant in both halves, does not persist or does not
        move the speed away from zero, when there is no limit, or with too few samples.
    slope_rad_s2 : float or None
        The late half's acceleration ``s_l`` [rad/s^2] (None with too few samples).
    """
    t = np.asarray(time_s, dtype=float)
    w = np.asarray(wheel_speed_rad_s, dtype=float)
    if t.size == 0:
        return None, None
    start = t[-1] - DRIFT_FIT_FRACTION * (t[-1] - t[0]) - 1e-12
    middle = 0.5 * (start + t[-1])
    early = (t >= start) & (t < middle)
    late = t >= middle
    if min(np.count_nonzero(early), np.count_nonzero(late)) < DRIFT_MIN_SAMPLES:
        return None, None
    if not np.all(np.isfinite(w[early | late])):
        return None, None
    s_e, _, noise_e = _line(t[early], w[early])
    s_l, end, noise_l = _line(t[late], w[late])
    ww = w[late]
    last = float(np.mean(ww[-max(DRIFT_MIN_SAMPLES, ww.size // 10) :]))
    span = t[-1] - t[late][0]  # each half's duration
    significant = min(abs(s_e) / max(noise_e, 1e-300), abs(s_l) / max(noise_l, 1e-300))
    significant = significant * span > DRIFT_SIGNIFICANCE
    persists = s_e * s_l > 0.0 and abs(s_l) >= DRIFT_PERSISTENCE * abs(s_e)
    away = s_l * end > 0.0 and s_l * last > 0.0
    if not math.isfinite(limit_rad_s) or not (significant and persists and away):
        return None, s_l
    return max(0.0, (limit_rad_s - abs(end)) / abs(s_l)), s_l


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
