"""The loop's plan: what the loop needs of the experiments and the bicycles, read in one place.

:func:`plan_group` turns the configs of one group (bicycles that share a model) and their
parameters into a :class:`LoopPlan`; :func:`group_key` says which configs can share a model.
Every read of a :class:`~sbtwb_sim.sim.config.SimConfig` by the loop is here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..physics.drive import Drive
from ..plant import BikeParameters
from ..settings import LoopSettings
from ..sim.config import SensorConfig, SimConfig, loop_timing
from ..task.faults import FaultSchedule, build_faults
from ..task.judge import OutcomeRules
from ..task.schedule import Schedule, build_schedule

__all__ = ["BikePlan", "LoopPlan", "group_key", "plan_group"]


@dataclass(frozen=True)
class BikePlan:
    """One bicycle of a batch: its parameters, drive, sensor, schedule and rules.

    Attributes
    ----------
    params : BikeParameters
        The bicycle.
    drive : Drive
        Its motor driver (supply, current limit).
    samples : int
        Loop samples of its run, t = 0 included.
    schedule : Schedule
        Its disturbances.
    sensor : SensorConfig
        Its sensor model (``imu`` says whether it is the IMU).
    seed : int
        The root of its noise streams.
    anti_windup : str
        Its controller's anti-windup scheme.
    delayed : bool
        The command is applied one sample late.
    rules : OutcomeRules
        How its run is judged.
    faults : FaultSchedule
        Its faults per sample.
    timing : tuple of float
        Its readings' delay [s], jitter [s] and missed-sample rate (all 0: the plain loop).
    """

    params: BikeParameters
    drive: Drive
    samples: int
    schedule: Schedule
    sensor: SensorConfig
    seed: int
    anti_windup: str
    delayed: bool
    rules: OutcomeRules
    faults: FaultSchedule
    timing: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def imu(self) -> bool:
        """The bicycle measures with the IMU (else the ideal sensor)."""
        return self.sensor.model == "imu"

    @property
    def fall_limit_rad(self) -> float:
        """The fall limit on ``|theta|`` [rad]."""
        return math.radians(self.rules.fall_limit_deg)


@dataclass(frozen=True)
class LoopPlan:
    """The bicycles of one model and what they share.

    Attributes
    ----------
    model : str
        The model kind.
    rate_hz, period_s : float
        The loop rate [Hz] and period [s].
    substeps : int
        Physics steps per loop period.
    physics_dt_s : float
        The physics step [s].
    discretization : str
        The controller's discretisation.
    configs : list of SimConfig
        The experiments, for the model kind (which builds and starts the bicycles from them).
    bikes : list of BikePlan
        One per config.
    """

    model: str
    rate_hz: float
    period_s: float
    substeps: int
    physics_dt_s: float
    discretization: str
    configs: list[SimConfig]
    bikes: list[BikePlan]

    @property
    def samples(self) -> int:
        """The longest run's samples."""
        return max(b.samples for b in self.bikes)


def group_key(config: SimConfig, params: BikeParameters) -> tuple[object, ...]:
    """What bicycles of one model must share: the model kind, loop rate, physics step,
    discretisation and gravity."""
    loop = config.loop
    return (loop.model, loop.loop_rate_hz, loop.physics_dt_s, loop.discretization, params.g)


def _drive(loop: LoopSettings, params: BikeParameters) -> Drive:
    return Drive.of(
        params,
        loop.supply_v,
        loop.current_limit_a,
        battery=loop.battery,
        dead_band_v=loop.dead_band_v,
        pwm_bits=loop.pwm_bits,
    )


def _bike(config: SimConfig, params: BikeParameters, period: float) -> BikePlan:
    samples = loop_timing(config)[2]
    loop = config.loop
    return BikePlan(
        params=params,
        drive=_drive(loop, params),
        samples=samples,
        schedule=build_schedule(config.pushes, config.winds, config.loads, period, samples),
        sensor=config.loop.sensor,
        seed=config.seed,
        anti_windup=config.loop.anti_windup,
        delayed=config.loop.delay_samples == 1,
        rules=OutcomeRules(config.fall_limit_deg, config.settle_band_deg, config.settle_hold_s),
        faults=build_faults(config.faults, period, samples),
        timing=(loop.sensor_delay_s, loop.jitter_s, loop.missed_sample_rate),
    )


def plan_group(configs: Sequence[SimConfig], params: Sequence[BikeParameters]) -> LoopPlan:
    """The plan of configs that share a model (:func:`group_key`), one parameter set each."""
    first = configs[0]
    period, substeps, _ = loop_timing(first)
    return LoopPlan(
        model=first.loop.model,
        rate_hz=first.loop.loop_rate_hz,
        period_s=period,
        substeps=substeps,
        physics_dt_s=first.loop.physics_dt_s,
        discretization=first.loop.discretization,
        configs=list(configs),
        bikes=[_bike(c, p, period) for c, p in zip(configs, params, strict=True)],
    )
