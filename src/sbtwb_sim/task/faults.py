"""The faults of a run, per loop sample: sensor dropouts, encoder faults, spikes, sags, misses.

A scenario's ``[[faults]]`` (:class:`~sbtwb_sim.sim.config.Fault`) act on the samples ``t_k`` in
``[start_s, start_s + duration_s)``, from the first sample at or after ``start_s`` to the first
one at or after the end (excluded; a duration of 0 covers no sample and changes nothing):

- ``imu_dropout``: the IMU's readings (gyro and accelerometer; the true tilt and rate with the
  ideal sensor) are the last ones before the dropout, held; the complementary filter goes on
  integrating the held gyro rate;
- ``encoder_stuck``: the encoder's count is held (the speed estimate falls to 0 within its
  window; with the ideal sensor the flywheel speed reads 0);
- ``encoder_glitch``: from ``start_s`` the count is off by ``counts`` (a burst of lost or extra
  pulses; with the ideal sensor the speed reads the step's one-sample derivative
  ``counts 2 pi / (ppr T)`` at that sample);
- ``gyro_spike``: ``rate_rad_s`` is added to the gyro's tilt rate;
- ``supply_sag``: the supply is at most ``supply_v``;
- ``missed_samples``: every sample's reading is lost; the controller runs on the last reading
  it got (as a missed sample of ``missed_sample_rate``).

:func:`build_faults` makes one run's :class:`FaultSchedule` and its events (the fault's kind is
the event's kind); :class:`BatchFaults` lays out the schedules of a batch sample by sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .result import Event
from .schedule import sample_at

__all__ = ["BatchFaults", "Fault", "FaultSchedule", "build_faults"]


class Fault(Protocol):
    """A fault over an interval (a scenario's ``[[faults]]``)."""

    @property
    def kind(self) -> str:
        """The fault's kind."""

    @property
    def start_s(self) -> float:
        """When it starts [s]."""

    @property
    def duration_s(self) -> float:
        """How long it lasts [s]."""

    @property
    def supply_v(self) -> float | None:
        """The sagged supply [V]."""

    @property
    def rate_rad_s(self) -> float:
        """The gyro spike [rad/s]."""

    @property
    def counts(self) -> int:
        """The encoder glitch's counts."""


_WHAT = {
    "imu_dropout": "IMU dropout (last reading held)",
    "encoder_stuck": "encoder stuck (count held)",
    "missed_samples": "missed samples (last reading used)",
}


@dataclass
class FaultSchedule:
    """One run's faults per sample (``n`` samples).

    Attributes
    ----------
    imu_hold, encoder_hold, missed : ndarray of bool
        The IMU's readings held, the encoder's count held, the sample's reading lost.
    gyro_add : ndarray
        Added to the gyro's tilt rate [rad/s].
    encoder_offset : ndarray of int
        Counts added to the encoder's count.
    glitch_step : ndarray of int
        The counts the offset jumps by at sample k (for the ideal sensor's speed).
    supply_cap : ndarray
        The supply's cap [V] (inf: none).
    events : list of Event
        One per fault, at its first sample.
    """

    imu_hold: np.ndarray
    encoder_hold: np.ndarray
    missed: np.ndarray
    gyro_add: np.ndarray
    encoder_offset: np.ndarray
    glitch_step: np.ndarray
    supply_cap: np.ndarray
    events: list[Event]


def _event(fault: Fault, time_s: float, samples: int, period: float) -> Event:
    data = {"start_s": fault.start_s, "duration_s": fault.duration_s, "samples": samples}
    if fault.kind == "encoder_glitch":
        data = {"start_s": fault.start_s, "counts": fault.counts}
        message = f"encoder glitch of {fault.counts:+d} counts"
    elif fault.kind == "gyro_spike":
        data["rate_rad_s"] = fault.rate_rad_s
        message = f"gyro spike of {fault.rate_rad_s:g} rad/s for {samples * period:g} s"
    elif fault.kind == "supply_sag":
        data["supply_v"] = float(fault.supply_v)  # type: ignore[arg-type]
        message = f"supply sag to {fault.supply_v:g} V for {samples * period:g} s"
    else:
        message = f"{_WHAT[fault.kind]} for {samples * period:g} s"
    return Event(time_s, fault.kind, message, data)


def build_faults(faults: Sequence[Fault], period: float, n: int) -> FaultSchedule:
    """One run's :class:`FaultSchedule` over ``n`` samples of ``period`` [s]."""
    sched = FaultSchedule(
        imu_hold=np.zeros(n, dtype=bool),
        encoder_hold=np.zeros(n, dtype=bool),
        missed=np.zeros(n, dtype=bool),
        gyro_add=np.zeros(n),
        encoder_offset=np.zeros(n, dtype=np.int64),
        glitch_step=np.zeros(n, dtype=np.int64),
        supply_cap=np.full(n, math.inf),
        events=[],
    )
    for fault in faults:
        first = min(sample_at(fault.start_s, period), n)
        stop = min(sample_at(fault.start_s + fault.duration_s, period), n)
        window = slice(first, stop)
        if fault.kind == "imu_dropout":
            sched.imu_hold[window] = True
        elif fault.kind == "encoder_stuck":
            sched.encoder_hold[window] = True
        elif fault.kind == "missed_samples":
            sched.missed[window] = True
        elif fault.kind == "gyro_spike":
            sched.gyro_add[window] += fault.rate_rad_s
        elif fault.kind == "supply_sag":
            cap = sched.supply_cap[window]
            sched.supply_cap[window] = np.minimum(cap, float(fault.supply_v))  # type: ignore[arg-type]
        elif fault.kind == "encoder_glitch":
            sched.encoder_offset[first:] += fault.counts
            if first < n:
                sched.glitch_step[first] += fault.counts
            stop = first
        sched.events.append(_event(fault, first * period, stop - first, period))
    return sched


class BatchFaults:
    """The fault schedules of a batch, sample by sample (arrays of shape (samples, N)).

    Attributes
    ----------
    any_imu_hold, any_encoder, any_missed, any_gyro, any_sag : bool
        Some bicycle has a fault of that kind (the loop skips the rest).
    """

    def __init__(self, schedules: Sequence[FaultSchedule], samples: int) -> None:
        def lay(name: str, fill: float | bool | int, dtype: type) -> np.ndarray:
            out = np.full((samples, len(schedules)), fill, dtype=dtype)
            for i, s in enumerate(schedules):
                column = getattr(s, name)
                out[: column.size, i] = column
            return out

        self.imu_hold = lay("imu_hold", False, bool)
        self.encoder_hold = lay("encoder_hold", False, bool)
        self.missed = lay("missed", False, bool)
        self.gyro_add = lay("gyro_add", 0.0, float)
        self.encoder_offset = lay("encoder_offset", 0, np.int64)
        self.glitch_step = lay("glitch_step", 0, np.int64)
        self.supply_cap = lay("supply_cap", math.inf, float)
        self.any_imu_hold = bool(self.imu_hold.any())
        self.any_encoder = bool(self.encoder_hold.any() or self.encoder_offset.any())
        self.any_missed = bool(self.missed.any())
        self.any_gyro = bool(self.gyro_add.any())
        self.any_sag = bool(np.isfinite(self.supply_cap).any())
        self.any_sensor = self.any_imu_hold or self.any_encoder or self.any_gyro
