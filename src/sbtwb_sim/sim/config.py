"""What one simulated experiment is: the typed form of a scenario file (``scenarios/README.md``).

Sign convention: theta > 0 is the tilt the paper calls positive. A disturbance force with
``force_n > 0`` pushes the frame towards larger theta; a payload ``offset_m > 0`` sits on the side
of positive theta and adds a lean torque towards it.

**One validator.** :class:`SimConfig` and its :class:`~sbtwb_sim.settings.LoopSettings` check
themselves when they are made (``__post_init__``, so also after ``dataclasses.replace``): the type
and range of every key (:data:`KEYS`, the same table ``scenarios/README.md`` documents, through
:class:`~sbtwb_sim.schema.Key`) and the checks that involve two keys. Errors are
:class:`~sbtwb_sim.errors.InputError` naming the key as a scenario file writes it
(``simulation.physics_dt_s``, ``push.0.force_n``); the scenario parser only maps a file's tables
onto these classes and adds the file's name to the error. Numbers are normalised (an ``int`` for a
float key becomes a float; ``supply_v = inf`` becomes None, the unlimited supply).
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any

from ..riding.settings import RIDE_KEYS, RideSettings
from ..schema import Key, check_fields, err
from ..settings import (
    ANTI_WINDUP,
    BATTERY_KEYS,
    LOOP_KEYS,
    MODEL_KIND_NAMES,
    PHYSICS_DT_TOLERANCE,
    SENSOR_KEYS,
    BatteryConfig,
    LoopSettings,
    SensorConfig,
)
from ..wheel_parameters import WheelParameters

__all__ = [
    "ANTI_WINDUP",
    "FAULT_KINDS",
    "KEYS",
    "MODEL_KIND_NAMES",
    "PHYSICS_DT_TOLERANCE",
    "SEED_KEY",
    "BatteryConfig",
    "Fault",
    "Key",
    "LoadChange",
    "LoopSettings",
    "Push",
    "SensorConfig",
    "SimConfig",
    "Wind",
    "loop_timing",
]

_F = "float"
FAULT_KINDS: tuple[str, ...] = (
    "imu_dropout",
    "encoder_stuck",
    "encoder_glitch",
    "gyro_spike",
    "supply_sag",
    "missed_samples",
)
"""The fault kinds of a scenario's ``[[faults]]`` (:mod:`sbtwb_sim.task.faults`)."""
SEED_KEY = Key("seed", "int", 0, 2**63 - 1)
"""``[simulation] seed``: the seed of every random draw (also ``sbtwb run --seed``)."""

#: The task's keys of ``[simulation]`` before and after the loop's (the file format's order).
_TASK_HEAD: tuple[Key, ...] = (
    Key("duration_s", _F, 0.0, 3600.0, lo_open=True),
    Key("theta0_deg", _F, -90.0, 90.0, lo_open=True, hi_open=True),
)
_TASK_TAIL: tuple[Key, ...] = (
    Key("fall_limit_deg", _F, 0.0, 90.0, lo_open=True, hi_open=True),
    Key("settle_band_deg", _F, 0.0, 90.0, lo_open=True, hi_open=True),
    Key("settle_hold_s", _F, 0.0, 3600.0),
    SEED_KEY,
)
#: The keys of each table and their ranges (``scenarios/README.md`` documents the same).
KEYS: dict[str, tuple[Key, ...]] = {
    "simulation": (*_TASK_HEAD, *LOOP_KEYS, *_TASK_TAIL),
    "sensor": SENSOR_KEYS,
    "push": (
        Key("time_s", _F, 0.0, 3600.0, required=True),
        Key("force_n", _F, -10_000.0, 10_000.0, required=True),
        Key("duration_s", _F, 0.0, 3600.0, lo_open=True, required=True),
        Key("height_m", _F, 0.0, 5.0, required=True),
    ),
    "wind": (
        Key("start_s", _F, 0.0, 3600.0, required=True),
        Key("stop_s", _F, 0.0, 3600.0, lo_open=True, required=True),
        Key("force_n", _F, -10_000.0, 10_000.0, required=True),
        Key("height_m", _F, 0.0, 5.0, required=True),
    ),
    "wheels": (  # the wheels model's WheelParameters (sbtwb_sim.wheel_parameters)
        Key("wheel_radius_m", _F, 0.0, 2.0, lo_open=True),
        Key("wheelbase_m", _F, 0.0, 10.0, lo_open=True),
        Key("crown_radius_m", _F, 0.0, 1.0, lo_open=True),
        Key("friction", _F, 0.0, 10.0, lo_open=True),
        Key("wheel_mass_kg", _F, 0.0, 100.0, lo_open=True),
        Key("wheel_spin_inertia_kg_m2", _F, 0.0, 100.0, lo_open=True),
        Key("wheel_diametral_inertia_kg_m2", _F, 0.0, 100.0, lo_open=True),
        Key("contact_timeconst_s", _F, 0.0, 1.0, lo_open=True),
        Key("contact_dampratio", _F, 0.0, 100.0, lo_open=True),
        Key("contact_impedance", _F, 0.0, 1.0, lo_open=True, hi_open=True),
        Key("forward_speed_m_s", _F, -20.0, 20.0),
        Key("drive_gain_n_m_s", _F, 0.0, 1000.0, lo_open=True),
    ),
    "battery": BATTERY_KEYS,
    "faults": (
        Key("kind", "choice", choices=FAULT_KINDS, required=True),
        Key("start_s", _F, 0.0, 3600.0, required=True),
        Key("duration_s", _F, 0.0, 3600.0),
        Key("supply_v", "optional_float", 0.0, 10_000.0, lo_open=True),
        Key("rate_rad_s", _F, -1000.0, 1000.0),
        Key("counts", "int", -1_000_000, 1_000_000),
    ),
    "ride": RIDE_KEYS,  # the steer model's RideSettings (sbtwb_sim.riding.settings)
    "load": (
        Key("mass_kg", _F, 0.0, 1000.0, lo_open=True, required=True),
        Key("height_m", _F, 0.0, 5.0, required=True),
        Key("add_s", _F, 0.0, 3600.0, required=True),
        Key("remove_s", "optional_float", 0.0, 3600.0, lo_open=True),
        Key("offset_m", _F, -5.0, 5.0),
    ),
}
_LOOP_FIELDS = tuple(f.name for f in fields(LoopSettings))


def loop_timing(config: SimConfig) -> tuple[float, int, int]:
    """The loop's timing of a (valid) configuration.

    Returns
    -------
    period_s : float
        The loop period ``T = 1 / loop_rate_hz`` [s].
    substeps : int
        MuJoCo steps per period, ``T / physics_dt_s``.
    samples : int
        Loop samples from t = 0 to the end, ``round(duration_s / T) + 1``.
    """
    period = 1.0 / config.loop.loop_rate_hz
    return period, round(period / config.loop.physics_dt_s), round(config.duration_s / period) + 1


@dataclass(frozen=True)
class Push:
    """A lateral impulse on the frame.

    Attributes
    ----------
    time_s : float
        When the push starts [s].
    force_n : float
        Lateral force [N], positive towards +theta.
    duration_s : float
        How long it lasts [s]; the impulse is ``force_n * duration_s`` [N s].
    height_m : float
        Height above the ground contact line where it acts [m].
    """

    time_s: float
    force_n: float
    duration_s: float
    height_m: float


@dataclass(frozen=True)
class Wind:
    """A constant lateral force over an interval (side wind), acting at ``height_m``.

    Attributes
    ----------
    start_s, stop_s : float
        The interval [s].
    force_n : float
        Lateral force [N], positive towards +theta.
    height_m : float
        Height of the centre of pressure above the contact line [m].
    """

    start_s: float
    stop_s: float
    force_n: float
    height_m: float


@dataclass(frozen=True)
class LoadChange:
    """A payload rigidly fixed to the frame between two times.

    Attributes
    ----------
    mass_kg : float
        Payload mass [kg] (a point mass).
    height_m : float
        Height above the contact line [m].
    add_s : float
        When it is put on [s].
    remove_s : float or None
        When it is taken off [s]; None keeps it to the end.
    offset_m : float
        Lateral offset from the frame's plane [m], positive on the +theta side.
    """

    mass_kg: float
    height_m: float
    add_s: float
    remove_s: float | None = None
    offset_m: float = 0.0


@dataclass(frozen=True)
class Fault:
    """A sensor, driver or timing fault over an interval (a scenario's ``[[faults]]``).

    Attributes
    ----------
    kind : str
        One of :data:`FAULT_KINDS`: ``imu_dropout`` (the IMU's last readings held),
        ``encoder_stuck`` (the count held), ``encoder_glitch`` (the count jumps by ``counts``
        and stays off by them), ``gyro_spike`` (``rate_rad_s`` added to the gyro's tilt rate),
        ``supply_sag`` (the supply drops to ``supply_v``), ``missed_samples`` (every sample's
        reading lost: the controller runs on the last one).
    start_s : float
        When it starts [s].
    duration_s : float
        How long it lasts [s] (the samples in ``[start_s, start_s + duration_s)``; 0: none;
        ``encoder_glitch`` is a step and ignores it).
    supply_v : float or None
        The sagged supply [V] (``supply_sag`` only, required there).
    rate_rad_s : float
        The spike added to the tilt rate [rad/s] (``gyro_spike``).
    counts : int
        The counts gained (lost, when negative) at the glitch (``encoder_glitch``).
    """

    kind: str
    start_s: float
    duration_s: float = 0.0
    supply_v: float | None = None
    rate_rad_s: float = 0.0
    counts: int = 0


@dataclass(frozen=True, init=False)
class SimConfig:
    """One experiment: initial state, how the loop runs, disturbances, outcome rules.

    Attributes
    ----------
    duration_s : float
        Simulated time [s].
    theta0_deg : float
        Initial tilt [deg]; everything else starts at rest, the controller state at zero.
    loop : LoopSettings
        How the loop runs: rate, discretisation, physics step, delay, supply, current limit,
        anti-windup, model kind, sensors (:mod:`sbtwb_sim.settings`).
    wheels : WheelParameters
        The wheels, tyres and floor contact of the ``"wheels"`` model (a scenario's ``[wheels]``
        table); only the wheels model may change them.
    ride : RideSettings
        How the ``"steer"`` model rides (a scenario's ``[ride]`` table): speed profile, turn,
        steering law, steering servo; only the steer model may change it.
    fall_limit_deg : float
        |theta| beyond this is a fall [deg]; the run stops there.
    settle_band_deg : float
        Band around upright that counts as settled [deg].
    settle_hold_s : float
        The final stretch of the run that must stay inside the band for ``balanced`` [s].
    seed : int
        Seed of every random draw (sensor noise). Same seed, same result.
    pushes, winds, loads : tuple
        Disturbances and load changes.
    faults : tuple of Fault
        Sensor, driver and timing faults (:mod:`sbtwb_sim.task.faults`).

    The constructor and :func:`dataclasses.replace` also take the fields of
    :class:`LoopSettings` by name (``SimConfig(supply_v=None)``, ``replace(c, anti_windup=...)``):
    they replace those of ``loop``. They are read only through ``loop`` (``config.loop.supply_v``).
    """

    duration_s: float = 5.0
    theta0_deg: float = 0.0
    loop: LoopSettings = field(default_factory=LoopSettings)
    wheels: WheelParameters = field(default_factory=WheelParameters)
    ride: RideSettings = field(default_factory=RideSettings)
    fall_limit_deg: float = 30.0
    settle_band_deg: float = 0.1
    settle_hold_s: float = 0.5
    seed: int = 0
    pushes: tuple[Push, ...] = ()
    winds: tuple[Wind, ...] = ()
    loads: tuple[LoadChange, ...] = ()
    faults: tuple[Fault, ...] = ()

    def __init__(self, **values: Any) -> None:
        loop_values = {k: values.pop(k) for k in _LOOP_FIELDS if k in values}
        loop = values.pop("loop", None)
        if loop is not None and not isinstance(loop, LoopSettings):
            raise err(None, "loop", loop, "must be a LoopSettings")
        if loop_values:
            loop = LoopSettings(**loop_values) if loop is None else replace(loop, **loop_values)
        values["loop"] = loop if loop is not None else LoopSettings()
        for f in fields(self):
            if f.name in values:
                value = values.pop(f.name)
            elif f.default is not MISSING:
                value = f.default
            else:
                value = f.default_factory()  # type: ignore[misc]
            object.__setattr__(self, f.name, value)
        if values:
            raise TypeError(f"SimConfig got unexpected keywords {sorted(values)}")
        self.__post_init__()

    def __post_init__(self) -> None:
        check_fields(self, _TASK_HEAD + _TASK_TAIL, "simulation")
        if not isinstance(self.wheels, WheelParameters):
            raise err(None, "wheels", self.wheels, "must be a WheelParameters")
        check_fields(self.wheels, KEYS["wheels"], "wheels")
        if not isinstance(self.ride, RideSettings):
            raise err(None, "ride", self.ride, "must be a RideSettings")
        kinds = (
            ("pushes", "push", Push),
            ("winds", "wind", Wind),
            ("loads", "load", LoadChange),
            ("faults", "faults", Fault),
        )
        for attr, table, cls in kinds:
            items = getattr(self, attr)
            if not isinstance(items, tuple | list):
                raise err(None, table, items, f"must be a sequence of {cls.__name__}")
            for i, item in enumerate(items):
                if not isinstance(item, cls):
                    raise err(None, f"{table}.{i}", item, f"must be a {cls.__name__}")
                check_fields(item, KEYS[table], f"{table}.{i}")
            if isinstance(items, list):
                object.__setattr__(self, attr, tuple(items))
        self._cross_checks()

    def _cross_checks(self) -> None:
        """Checks that involve two keys (each error names the key that has to change)."""
        if self.loop.model not in ("wheels", "steer") and self.wheels != WheelParameters():
            raise err(
                None,
                "simulation.model",
                self.loop.model,
                "must be 'wheels' or 'steer' for a [wheels] table (the hinge model has no wheels)",
            )
        if self.loop.model != "steer" and self.ride != RideSettings():
            raise err(
                None,
                "simulation.model",
                self.loop.model,
                "must be 'steer' for a [ride] table (only the steer model steers)",
            )
        if self.wheels.crown_radius_m >= self.wheels.wheel_radius_m:
            raise err(
                None,
                "wheels.crown_radius_m",
                self.wheels.crown_radius_m,
                f"must be below wheel_radius_m = {self.wheels.wheel_radius_m:g}",
            )
        if abs(self.theta0_deg) >= self.fall_limit_deg:
            raise err(
                None,
                "simulation.theta0_deg",
                self.theta0_deg,
                f"|theta0| must be below fall_limit_deg = {self.fall_limit_deg:g}",
            )
        if self.settle_band_deg >= self.fall_limit_deg:
            raise err(
                None,
                "simulation.settle_band_deg",
                self.settle_band_deg,
                f"must be below fall_limit_deg = {self.fall_limit_deg:g}",
            )
        if self.settle_hold_s > self.duration_s:
            raise err(
                None,
                "simulation.settle_hold_s",
                self.settle_hold_s,
                f"must not exceed duration_s = {self.duration_s:g}",
            )
        self._event_checks()

    def _event_checks(self) -> None:
        """Every event starts inside the run and ends after it starts."""
        for i, push in enumerate(self.pushes):
            self._before_end(f"push.{i}.time_s", push.time_s)
        for i, wind in enumerate(self.winds):
            if wind.stop_s <= wind.start_s:
                raise err(
                    None,
                    f"wind.{i}.stop_s",
                    wind.stop_s,
                    f"must be after start_s = {wind.start_s:g}",
                )
            self._before_end(f"wind.{i}.start_s", wind.start_s)
        for i, fault in enumerate(self.faults):
            self._before_end(f"faults.{i}.start_s", fault.start_s)
            if fault.kind == "supply_sag" and fault.supply_v is None:
                raise err(None, f"faults.{i}.supply_v", None, "a supply_sag needs supply_v [V]")
        for i, load in enumerate(self.loads):
            self._before_end(f"load.{i}.add_s", load.add_s)
            if load.remove_s is not None and load.remove_s <= load.add_s:
                raise err(
                    None,
                    f"load.{i}.remove_s",
                    load.remove_s,
                    f"must be after add_s = {load.add_s:g}",
                )

    def _before_end(self, key: str, time_s: float) -> None:
        """An event's start ``time_s`` [s] must fall inside the run."""
        if time_s >= self.duration_s:
            raise err(
                None,
                key,
                time_s,
                f"must be before the end of the run (duration_s = {self.duration_s:g})",
            )
