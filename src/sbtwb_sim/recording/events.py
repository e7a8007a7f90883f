"""A run's events as a text log on the ``sim_time`` timeline (ticks on the viewer's time panel).

The log holds the run's own :class:`~sbtwb_sim.task.result.Event` list (pushes, wind, load changes,
the fall, the outcome). A fall time or an outcome the simulation did not put in the list is added,
so that every recording says how each run ended; an interrupted run says so too.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from ..sim.config import FAULT_KINDS
from ..task.result import Event, RunResult
from .naming import Entities
from .series import time_column

__all__ = ["LEVELS", "complete_events", "level_of", "log_events"]

#: Log level of each event kind (anything else is INFO); a fault (``[[faults]]``) is a warning.
LEVELS: dict[str, str] = {
    "fell": "WARN",
    "diverged": "ERROR",
    "interrupted": "WARN",
    **dict.fromkeys(FAULT_KINDS, "WARN"),
}

_OUTCOME_LEVELS = {"balanced": "INFO", "upright": "WARN", "fell": "WARN", "diverged": "ERROR"}


def level_of(event: Event, result: RunResult) -> str:
    """The text-log level of ``event`` (``"INFO"``, ``"WARN"``, ``"ERROR"``)."""
    if event.kind == "outcome":
        return _OUTCOME_LEVELS.get(result.outcome, "INFO")
    return LEVELS.get(event.kind, "INFO")


def _end_time(result: RunResult) -> float:
    time_s = np.asarray(result.time_s)
    return float(time_s[-1]) if time_s.size else 0.0


def _outcome_message(result: RunResult) -> str:
    parts = [
        f"{result.controller}: {result.outcome}",
        f"max |theta| {result.max_abs_tilt_deg:.3g} deg",
    ]
    if result.settling_time_s is not None:
        parts.append(f"settling {result.settling_time_s:.3g} s")
    parts.append(f"max |U| {result.max_abs_voltage_v:.3g} V")
    return ", ".join(parts)


def complete_events(result: RunResult, *, interrupted: bool = False) -> list[Event]:
    """The run's events, in time order, with the fall, the outcome and an interruption added.

    Parameters
    ----------
    result : RunResult
        The run.
    interrupted : bool
        The run was stopped by the user (Ctrl-C) at its last sample.

    Returns
    -------
    list of Event
    """
    events = list(result.events)
    kinds = {e.kind for e in events}
    end = _end_time(result)
    if result.fall_time_s is not None and "fell" not in kinds:
        events.append(
            Event(
                float(result.fall_time_s),
                "fell",
                f"{result.controller}: fell at {result.fall_time_s:.4g} s",
                {"fall_time_s": float(result.fall_time_s)},
            )
        )
    if interrupted:
        events.append(
            Event(end, "interrupted", f"{result.controller}: interrupted at {end:.4g} s", {})
        )
    if "outcome" not in kinds and not interrupted:
        events.append(Event(end, "outcome", _outcome_message(result), {"outcome": result.outcome}))
    events.sort(key=lambda e: e.time_s)
    return events


def log_events(
    rec: rr.RecordingStream,
    result: RunResult,
    label: str,
    *,
    interrupted: bool = False,
) -> list[Event]:
    """Log a run's events at ``/events/<label>`` (a text log on the ``sim_time`` timeline).

    Returns
    -------
    list of Event
        What was logged (see :func:`complete_events`).
    """
    events = complete_events(result, interrupted=interrupted)
    if not events:
        return events
    times = np.array([e.time_s for e in events], dtype=np.float64)
    rec.send_columns(
        Entities.events(label),
        indexes=[time_column(times)],
        columns=rr.TextLog.columns(
            text=[f"[{e.kind}] {e.message}" for e in events],
            level=[level_of(e, result) for e in events],
        ),
    )
    return events
