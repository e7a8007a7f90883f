"""The schedule of a run's disturbances: pushes, side wind and payloads, per loop sample.

Everything switches at loop samples. A push acts on the samples ``t_k`` in ``[time_s, time_s +
duration_s)`` rounded to whole periods (at least one); its force is scaled by ``duration_s /
(n T)`` so that the impulse is exactly ``force_n * duration_s``. A wind blows from the first
sample at or after ``start_s`` to the first one at or after ``stop_s`` (excluded). Loads go on
at the first sample at or after ``add_s`` and off at the first one at or after ``remove_s``; the
payloads on the frame at a sample are one rigid body (:func:`payload_of`).

:func:`build_schedule` makes one run's :class:`Schedule`; :class:`BatchSchedule` lays the
schedules of a batch out sample by sample, as the loop applies them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .result import Event

__all__ = [
    "BatchSchedule",
    "LoadChange",
    "Payload",
    "Push",
    "Schedule",
    "Wind",
    "build_schedule",
    "payload_of",
    "sample_at",
]


class Push(Protocol):
    """A lateral impulse on the frame (a scenario's ``[[push]]``)."""

    @property
    def time_s(self) -> float:
        """When it starts [s]."""

    @property
    def force_n(self) -> float:
        """The lateral force [N], positive towards +theta."""

    @property
    def duration_s(self) -> float:
        """How long it acts [s]."""

    @property
    def height_m(self) -> float:
        """Where it acts on the frame, above the contact line [m]."""


class Wind(Protocol):
    """A steady lateral force on the frame (a scenario's ``[[wind]]``)."""

    @property
    def start_s(self) -> float:
        """When it starts [s]."""

    @property
    def stop_s(self) -> float:
        """When it stops [s]."""

    @property
    def force_n(self) -> float:
        """The lateral force [N], positive towards +theta."""

    @property
    def height_m(self) -> float:
        """Where it acts on the frame [m]."""


class LoadChange(Protocol):
    """A point mass put on the frame and maybe taken off (a scenario's ``[[load]]``)."""

    @property
    def mass_kg(self) -> float:
        """Its mass [kg]."""

    @property
    def height_m(self) -> float:
        """Its height above the contact line [m]."""

    @property
    def offset_m(self) -> float:
        """Its lateral offset [m]."""

    @property
    def add_s(self) -> float:
        """When it goes on [s]."""

    @property
    def remove_s(self) -> float | None:
        """When it comes off [s] (None: never)."""


_EPS_T = 1e-9

Payload = tuple[float, tuple[float, float, float], tuple[float, float, float]]
"""A payload as one rigid body: (mass [kg], centre (x, y, z) in the frame [m], diagonal inertia
about the centre [kg m^2])."""


def sample_at(t: float, period: float) -> int:
    """The first sample index whose time is at or after ``t`` [s] (``period`` the loop's)."""
    return max(0, math.ceil(t / period - _EPS_T))


@dataclass
class Schedule:
    """One run's disturbances per sample, precomputed.

    Attributes
    ----------
    active : list of bool
        Any lateral force at sample k.
    force : ndarray
        The total lateral force [N].
    moment : ndarray
        The sum of force x height [N m] (the moment about the contact line when upright).
    payload : dict
        The payload (:data:`Payload`) from each sample where it changes.
    load_mass : ndarray
        The payload's mass [kg] at sample k.
    load_offset : ndarray
        The payload's mass x lateral offset [kg m] at sample k.
    events : list of Event
        The pushes, winds and load changes, at the samples they start.
    """

    active: list[bool]
    force: np.ndarray
    moment: np.ndarray
    payload: dict[int, Payload]
    load_mass: np.ndarray
    load_offset: np.ndarray
    events: list[Event]


def payload_of(active: Sequence[LoadChange]) -> Payload:
    """Combined point masses: (mass, centre (x, y, z) in the frame, diagonal inertia about it)."""
    mass = sum(ld.mass_kg for ld in active)
    if mass == 0.0:
        return 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    y = sum(ld.mass_kg * ld.offset_m for ld in active) / mass
    z = sum(ld.mass_kg * ld.height_m for ld in active) / mass
    iyy = sum(ld.mass_kg * (ld.height_m - z) ** 2 for ld in active)
    izz = sum(ld.mass_kg * (ld.offset_m - y) ** 2 for ld in active)
    # About x (the only axis the frame turns about) the combined inertia is exact.
    return mass, (0.0, y, z), (iyy + izz, iyy, izz)


def _push_event(push: Push, time_s: float) -> Event:
    impulse = push.force_n * push.duration_s
    return Event(
        time_s,
        "push",
        f"push of {push.force_n:g} N for {push.duration_s:g} s at {push.height_m:g} m "
        f"(impulse {impulse:g} N s)",
        {
            "force_n": push.force_n,
            "duration_s": push.duration_s,
            "height_m": push.height_m,
            "impulse_n_s": impulse,
        },
    )


def _load_event(on: bool, load: LoadChange, time_s: float) -> Event:
    data = {"mass_kg": load.mass_kg, "height_m": load.height_m, "offset_m": load.offset_m}
    if on:
        message = f"payload {load.mass_kg:g} kg at {load.height_m:g} m, offset {load.offset_m:g} m"
        return Event(time_s, "load_on", message, data)
    return Event(time_s, "load_off", f"payload {load.mass_kg:g} kg removed", data)


def _lateral_forces(
    pushes: Sequence[Push], winds: Sequence[Wind], period: float, n: int, events: list[Event]
) -> tuple[np.ndarray, np.ndarray]:
    """The total lateral force [N] and its moment [N m] per sample; appends the events."""
    force = np.zeros(n)
    moment = np.zeros(n)
    for push in pushes:
        first = sample_at(push.time_s, period)
        count = max(1, round(push.duration_s / period))
        scaled = push.force_n * push.duration_s / (count * period)
        force[first : first + count] += scaled
        moment[first : first + count] += scaled * push.height_m
        events.append(_push_event(push, first * period))
    for wind in winds:
        first, stop = sample_at(wind.start_s, period), sample_at(wind.stop_s, period)
        force[first:stop] += wind.force_n
        moment[first:stop] += wind.force_n * wind.height_m
        data = {"force_n": wind.force_n, "height_m": wind.height_m}
        message = f"side wind {wind.force_n:g} N at {wind.height_m:g} m"
        events.append(Event(first * period, "wind_on", message, data))
        events.append(Event(stop * period, "wind_off", "side wind stops", data))
    return force, moment


def build_schedule(
    pushes: Sequence[Push],
    winds: Sequence[Wind],
    loads: Sequence[LoadChange],
    period: float,
    n: int,
) -> Schedule:
    """One run's :class:`Schedule` over ``n`` samples of ``period`` [s] (module docstring)."""
    events: list[Event] = []
    force, moment = _lateral_forces(pushes, winds, period, n, events)
    changes: dict[int, list[tuple[bool, LoadChange]]] = {}
    for load in loads:
        changes.setdefault(sample_at(load.add_s, period), []).append((True, load))
        if load.remove_s is not None:
            changes.setdefault(sample_at(load.remove_s, period), []).append((False, load))
    payload = {}
    load_mass = np.zeros(n)
    load_offset = np.zeros(n)
    active: list[LoadChange] = []
    for k in sorted(changes):
        for on, load in changes[k]:
            if on:
                active.append(load)
            else:
                active.remove(load)
            events.append(_load_event(on, load, k * period))
        payload[k] = payload_of(active)
        mass = payload[k][0]
        load_mass[k:] = mass
        load_offset[k:] = mass * payload[k][1][1]
    return Schedule((force != 0.0).tolist(), force, moment, payload, load_mass, load_offset, events)


class BatchSchedule:
    """The schedules of a batch, sample by sample (one column per bicycle).

    Attributes
    ----------
    force, moment : ndarray, shape (samples, N)
        The lateral force [N] and its moment [N m] of every bicycle at every sample (zero where
        a run has none or is over).
    any_force : list of bool
        Some bicycle is pushed at sample k.
    payload_at : dict
        ``{k: [(bicycle, payload), ...]}``: the payloads that change at sample k.
    """

    def __init__(self, schedules: Sequence[Schedule], samples: int) -> None:
        count = len(schedules)
        self.force = np.zeros((samples, count))
        self.moment = np.zeros((samples, count))
        for i, schedule in enumerate(schedules):  # only the samples with a force
            pushed = np.flatnonzero((schedule.force != 0.0) | (schedule.moment != 0.0))
            self.force[pushed, i] = schedule.force[pushed]
            self.moment[pushed, i] = schedule.moment[pushed]
        self.any_force: list[bool] = np.any(self.force != 0.0, axis=1).tolist()
        self.payload_at: dict[int, list[tuple[int, Payload]]] = {}
        for i, schedule in enumerate(schedules):
            for k, value in schedule.payload.items():
                self.payload_at.setdefault(k, []).append((i, value))
