"""The verdict on one run: its outcome, settling, drift and the events of its log.

The rules are :mod:`sbtwb_sim.task.outcome`'s; this puts them together for one recorded run
(:func:`judge`) and writes its events: the schedule's up to the end of the run, then the fall or
the divergence, the settling, the drift and the outcome, in that order of kinds (each group by
time).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .outcome import DISTURBANCES, classify, drift, settling_time, since_last_disturbance
from .result import Event
from .termination import RunEnd

__all__ = ["OutcomeRules", "Verdict", "judge"]


@dataclass(frozen=True)
class OutcomeRules:
    """How a run is judged (``[outcome]`` of a scenario).

    Attributes
    ----------
    fall_limit_deg : float
        ``|theta|`` beyond this at a sample is a fall [deg].
    settle_band_deg : float
        The settle band [deg].
    settle_hold_s : float
        The final stretch that must stay in the band [s].
    """

    fall_limit_deg: float
    settle_band_deg: float
    settle_hold_s: float


@dataclass(frozen=True)
class Verdict:
    """What :func:`judge` finds (the fields of the same name in the run's result)."""

    outcome: str
    events: list[Event]
    fall_time_s: float | None
    settling_time_s: float | None
    max_abs_tilt_deg: float
    wheel_speed_trend_rad_s2: float | None
    drift_time_to_limit_s: float | None


def _drifting_event(end_s: float, trend: float, limit: float, to_limit: float) -> Event:
    return Event(
        end_s,
        "drifting",
        f"flywheel speed trends at {trend:.3g} rad/s^2 towards the {limit:.0f} rad/s "
        f"back-EMF limit (reached in about {to_limit:.0f} s)",
        {"slope_rad_s2": trend, "limit_rad_s": limit, "time_to_limit_s": to_limit},
    )


def _end_events(
    end: RunEnd, rules: OutcomeRules, t: np.ndarray, tilt: np.ndarray, period: float
) -> tuple[list[Event], float | None]:
    """The fall's and the divergence's events, and the fall's time (or None)."""
    events = []
    fall_time = None
    if end.fell:
        fall_time = float(t[-1])
        message = f"|theta| passed {rules.fall_limit_deg:g} deg"
        events.append(Event(fall_time, "fell", message, {"tilt_rad": float(tilt[-1])}))
    if end.diverged:
        when = float(end.count * period) if end.count else 0.0
        message = f"simulation diverged: {end.reason}"
        events.append(Event(when, "diverged", message, {"reason": end.reason}))
    return events, fall_time


def judge(
    time_s: np.ndarray,
    tilt_rad: np.ndarray,
    wheel_speed_rad_s: np.ndarray,
    end: RunEnd,
    rules: OutcomeRules,
    *,
    period_s: float,
    speed_limit_rad_s: float,
    scheduled: Sequence[Event],
    name: str,
    interrupted: bool,
) -> Verdict:
    """Judge one recorded run.

    Parameters
    ----------
    time_s, tilt_rad, wheel_speed_rad_s : ndarray
        The recorded samples [s], [rad], [rad/s] (``end.count`` of them).
    end : RunEnd
        How the loop stopped it.
    rules : OutcomeRules
        The outcome rules.
    period_s : float
        The loop period [s].
    speed_limit_rad_s : float
        The flywheel's back-EMF limit (inf: none) [rad/s].
    scheduled : sequence of Event
        The schedule's events (those after the end of the run are left out).
    name : str
        The controller's name, for the outcome's event.
    interrupted : bool
        The run was cut short by the user.
    """
    t, tilt, n = time_s, tilt_rad, end.count
    events = [e for e in scheduled if e.time_s <= (t[-1] if n else 0.0) + 1e-12]
    end_events, fall_time = _end_events(end, rules, t, tilt, period_s)
    events += end_events
    band = math.radians(rules.settle_band_deg)
    hold = rules.settle_hold_s
    settle = settling_time(t, tilt, band_rad=band, hold_s=hold)
    limit = speed_limit_rad_s
    to_limit, trend = drift(t, wheel_speed_rad_s, limit) if settle is not None else (None, None)
    outcome = classify(
        t,
        tilt,
        fell=end.fell,
        diverged=end.diverged,
        band_rad=band,
        hold_s=hold,
        time_to_limit_s=to_limit,
    )
    since = [e.time_s for e in events if e.kind in DISTURBANCES]
    settling = None if settle is None else since_last_disturbance(settle, since, period_s)
    if settling is not None and not (end.fell or end.diverged):
        last = max(since, default=0.0)
        data = {
            "band_deg": rules.settle_band_deg,
            "settling_time_s": settling,
            "last_disturbance_s": last,
        }
        after = f"the last disturbance at {last:.3g} s" if since else "the start"
        message = f"inside +-{rules.settle_band_deg:g} deg for good, {settling:.3g} s after {after}"
        events.append(Event(settle, "settled", message, data))
    if outcome == "drifting":
        events.append(_drifting_event(float(t[-1]), trend, limit, to_limit))  # type: ignore[arg-type]
    max_tilt = float(np.degrees(np.max(np.abs(tilt)))) if n else 0.0
    note = " (interrupted)" if interrupted else ""
    message = f"{name}: {outcome}{note}, max |theta| {max_tilt:.3g} deg"
    data = {"outcome": outcome, "interrupted": interrupted}
    events.append(Event(float(t[-1]) if n else 0.0, "outcome", message, data))
    events.sort(key=lambda e: (e.kind in ("drifting", "outcome"), e.kind == "outcome", e.time_s))
    return Verdict(outcome, events, fall_time, settling, max_tilt, trend, to_limit)
