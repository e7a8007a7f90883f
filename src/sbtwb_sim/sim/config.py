"""What one simulated experiment is: the typed form of a scenario file (``scenarios/README.md``).

Sign convention: theta > 0 is the tilt the paper calls positive. A disturbance force with
``force_n > 0`` pushes the frame towards larger theta; a payload ``offset_m > 0`` sits on the side
of positive theta and adds a lean torque towards it.

**One validator.** :class:`SimConfig` checks itself when it is made (``__post_init__``, so also
after ``dataclasses.replace``): the type and range of every key (:data:`KEYS`, the same table
``scenarios/README.md`` documents) and the checks that involve two keys. Errors are
:class:`~sbtwb_sim.errors.InputError` naming the key as a scenario file writes it
(``simulation.physics_dt_s``, ``push.0.force_n``); the scenario parser only maps a file's tables
onto these classes and adds the file's name to the error. Numbers are normalised (an ``int`` for a
float key becomes a float; ``supply_v = inf`` becomes None, the unlimited supply).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from ..errors import InputError

__all__ = [
    "ANTI_WINDUP",
    "KEYS",
    "MODELS",
    "PHYSICS_DT_TOLERANCE",
    "Key",
    "LoadChange",
    "Push",
    "SensorConfig",
    "SimConfig",
    "Wind",
    "loop_timing",
]

ANTI_WINDUP: tuple[str, ...] = ("none", "conditioning", "back_calculation")
"""The anti-windup schemes of the loop (:mod:`sbtwb_sim.sim.discrete`)."""

MODELS: list[str] = ["hinge"]
"""The MuJoCo model kinds ``[simulation] model`` accepts (the wheels model adds ``"wheels"``)."""

PHYSICS_DT_TOLERANCE = 1e-9
"""``physics_dt_s`` must divide the loop period to this relative tolerance."""


@dataclass(frozen=True)
class Key:
    """One key of the scenario format: its type and its admissible range.

    Attributes
    ----------
    name : str
        The key as written in the file.
    kind : {"float", "int", "choice", "supply", "optional_float"}
        ``supply``: a positive number, ``"unlimited"`` or ``inf``; ``optional_float``: a number or
        absent (None).
    lo, hi : float or None
        Bounds; ``lo_open``/``hi_open`` make them strict.
    choices : tuple of str
        The allowed strings of a ``choice`` key.
    required : bool
        The key must be present (no default).
    """

    name: str
    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | list[str] = ()
    required: bool = False

    def range_text(self) -> str:
        """The admissible range in words, e.g. ``"> 0 and <= 600"``."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        parts = []

        def fmt(x: float) -> str:
            return str(int(x)) if self.kind == "int" else f"{x:g}"

        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {fmt(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {fmt(self.hi)}")
        text = " and ".join(parts)
        if self.kind == "supply":
            return f"{text}, or 'unlimited' / inf"
        return text

    def in_range(self, value: float) -> bool:
        """Whether a number lies inside the bounds."""
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return False
        return not (self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi))

    def check(self, value: Any, key: str) -> Any:
        """Type- and range-check one value; return it normalised (float, int, str or None).

        ``key`` is the dotted name the error shows. A ``supply`` key maps ``inf`` to None (the
        string ``"unlimited"`` is the file's spelling, mapped by the parser); an
        ``optional_float`` accepts None.
        """
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise _err(key, value, f"must be {self.range_text()}")
            return value
        if value is None and self.kind in ("supply", "optional_float"):
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            kind = "an integer" if self.kind == "int" else "a number"
            raise _err(key, value, f"must be {kind} ({self.range_text()})")
        if self.kind == "int":
            if not isinstance(value, int):
                raise _err(key, value, f"must be an integer ({self.range_text()})")
            if not self.in_range(value):
                raise _err(key, value, f"out of range: must be {self.range_text()}")
            return int(value)
        number = float(value)
        if self.kind == "supply" and number == math.inf:
            return None
        if not math.isfinite(number):
            raise _err(key, value, "must be finite")
        if not self.in_range(number):
            raise _err(key, value, f"out of range: must be {self.range_text()}")
        return number


def _err(key: str, value: Any, message: str) -> InputError:
    return InputError(message, key=key, value=value, has_value=True)


_F = "float"
#: The keys of each table and their ranges (``scenarios/README.md`` documents the same).
KEYS: dict[str, tuple[Key, ...]] = {
    "simulation": (
        Key("duration_s", _F, 0.0, 3600.0, lo_open=True),
        Key("theta0_deg", _F, -90.0, 90.0, lo_open=True, hi_open=True),
        Key("loop_rate_hz", _F, 1.0, 100_000.0),
        Key("discretization", "choice", choices=("tustin", "zoh")),
        Key("physics_dt_s", _F, 0.0, 0.01, lo_open=True),
        Key("delay_samples", "int", 0, 1),
        Key("supply_v", "supply", 0.0, None, lo_open=True),
        Key("anti_windup", "choice", choices=ANTI_WINDUP),
        Key("model", "choice", choices=MODELS),
        Key("fall_limit_deg", _F, 0.0, 90.0, lo_open=True, hi_open=True),
        Key("settle_band_deg", _F, 0.0, 90.0, lo_open=True, hi_open=True),
        Key("settle_hold_s", _F, 0.0, 3600.0),
        Key("seed", "int", 0, 2**63 - 1),
    ),
    "sensor": (
        Key("model", "choice", choices=("ideal", "imu")),
        Key("gyro_noise_rad_s", _F, 0.0, 10.0),
        Key("gyro_bias_rad_s", _F, -10.0, 10.0),
        Key("accel_noise_m_s2", _F, 0.0, 100.0),
        Key("filter_time_constant_s", _F, 0.0, 100.0, lo_open=True),
        Key("encoder_ppr", "int", 1, 1_000_000),
        Key("imu_height_m", _F, 0.0, 2.0),
    ),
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
    "load": (
        Key("mass_kg", _F, 0.0, 1000.0, lo_open=True, required=True),
        Key("height_m", _F, 0.0, 5.0, required=True),
        Key("add_s", _F, 0.0, 3600.0, required=True),
        Key("remove_s", "optional_float", 0.0, 3600.0, lo_open=True),
        Key("offset_m", _F, -5.0, 5.0),
    ),
}


def _check_fields(obj: Any, table: str, where: str) -> None:
    """Check and normalise every field of a frozen dataclass against ``KEYS[table]``."""
    for spec in KEYS[table]:
        value = getattr(obj, spec.name)
        checked = spec.check(value, f"{where}.{spec.name}")
        if checked is not value:
            object.__setattr__(obj, spec.name, checked)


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
    period = 1.0 / config.loop_rate_hz
    return period, round(period / config.physics_dt_s), round(config.duration_s / period) + 1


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
class SensorConfig:
    """The tilt and flywheel sensors.

    Attributes
    ----------
    model : {"ideal", "imu"}
        ``ideal``: the controller sees the true tilt. ``imu``: MPU-6050-like accelerometer and gyro
        with noise and bias, fused by a complementary filter at the loop rate.
    gyro_noise_rad_s : float
        Gyro white-noise standard deviation per sample [rad/s].
    gyro_bias_rad_s : float
        Constant gyro bias [rad/s].
    accel_noise_m_s2 : float
        Accelerometer white-noise standard deviation per axis per sample [m/s^2].
    filter_time_constant_s : float
        Complementary filter time constant [s] (gyro trusted below it, accelerometer above).
    encoder_ppr : int
        Encoder pulses per revolution of the flywheel (the paper's encoder: 100).
    imu_height_m : float
        Height of the IMU on the frame above the ground contact line [m]. The accelerometer also
        feels the tangential acceleration ``imu_height_m * theta_ddot``, so low is better; the
        default sits on the bottom bracket (the paper does not say where its MPU-6050 is).
    """

    model: Literal["ideal", "imu"] = "ideal"
    gyro_noise_rad_s: float = 0.0015
    gyro_bias_rad_s: float = 0.002
    accel_noise_m_s2: float = 0.04
    filter_time_constant_s: float = 0.5
    encoder_ppr: int = 100
    imu_height_m: float = 0.05

    def __post_init__(self) -> None:
        _check_fields(self, "sensor", "sensor")


@dataclass(frozen=True)
class SimConfig:
    """One experiment: initial state, loop, actuator limit, sensors, disturbances, outcome rules.

    Attributes
    ----------
    duration_s : float
        Simulated time [s].
    theta0_deg : float
        Initial tilt [deg]; everything else starts at rest, the controller state at zero.
    loop_rate_hz : float
        Controller rate [Hz] (default 1 kHz).
    discretization : {"tustin", "zoh"}
        How the continuous controller is discretised at the loop rate.
    physics_dt_s : float
        MuJoCo time step [s]; must divide the loop period.
    delay_samples : int
        Computation delay: 0, or 1 (the voltage computed at sample k is applied at k+1).
    supply_v : float or None
        Supply limit [V]: U is clipped to +-supply_v. None is the paper's unlimited ideal actuator.
    anti_windup : {"none", "conditioning", "back_calculation"}
        How the controller's state follows the applied (limited) voltage
        (:mod:`sbtwb_sim.sim.discrete`); ``"none"`` updates it as if the command were applied.
    model : str
        The MuJoCo model kind (``"hinge"``: the bicycle on a hinge at the contact line).
    sensor : SensorConfig
        Sensor models.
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
    """

    duration_s: float = 5.0
    theta0_deg: float = 0.0
    loop_rate_hz: float = 1000.0
    discretization: Literal["tustin", "zoh"] = "tustin"
    physics_dt_s: float = 0.0005
    delay_samples: int = 0
    supply_v: float | None = 15.0
    anti_windup: Literal["none", "conditioning", "back_calculation"] = "conditioning"
    model: str = "hinge"
    sensor: SensorConfig = field(default_factory=SensorConfig)
    fall_limit_deg: float = 30.0
    settle_band_deg: float = 0.1
    settle_hold_s: float = 0.5
    seed: int = 0
    pushes: tuple[Push, ...] = ()
    winds: tuple[Wind, ...] = ()
    loads: tuple[LoadChange, ...] = ()

    def __post_init__(self) -> None:
        _check_fields(self, "simulation", "simulation")
        if not isinstance(self.sensor, SensorConfig):
            raise _err("sensor", self.sensor, "must be a SensorConfig")
        kinds = (("pushes", "push", Push), ("winds", "wind", Wind), ("loads", "load", LoadChange))
        for attr, table, cls in kinds:
            items = getattr(self, attr)
            if not isinstance(items, tuple | list):
                raise _err(table, items, f"must be a sequence of {cls.__name__}")
            for i, item in enumerate(items):
                if not isinstance(item, cls):
                    raise _err(f"{table}.{i}", item, f"must be a {cls.__name__}")
                _check_fields(item, table, f"{table}.{i}")
            if isinstance(items, list):
                object.__setattr__(self, attr, tuple(items))
        self._cross_checks()

    def _cross_checks(self) -> None:
        """Checks that involve two keys (each error names the key that has to change)."""
        if abs(self.theta0_deg) >= self.fall_limit_deg:
            raise _err(
                "simulation.theta0_deg",
                self.theta0_deg,
                f"|theta0| must be below fall_limit_deg = {self.fall_limit_deg:g}",
            )
        if self.settle_band_deg >= self.fall_limit_deg:
            raise _err(
                "simulation.settle_band_deg",
                self.settle_band_deg,
                f"must be below fall_limit_deg = {self.fall_limit_deg:g}",
            )
        if self.settle_hold_s > self.duration_s:
            raise _err(
                "simulation.settle_hold_s",
                self.settle_hold_s,
                f"must not exceed duration_s = {self.duration_s:g}",
            )
        period = 1.0 / self.loop_rate_hz
        sub = round(period / self.physics_dt_s)
        if sub < 1 or abs(sub * self.physics_dt_s - period) > PHYSICS_DT_TOLERANCE * period:
            raise _err(
                "simulation.physics_dt_s",
                self.physics_dt_s,
                f"must divide the loop period 1/loop_rate_hz = {period:g} s exactly "
                f"(to a relative {PHYSICS_DT_TOLERANCE:g})",
            )
        for i, push in enumerate(self.pushes):
            self._before_end(f"push.{i}.time_s", push.time_s)
        for i, wind in enumerate(self.winds):
            if wind.stop_s <= wind.start_s:
                raise _err(
                    f"wind.{i}.stop_s", wind.stop_s, f"must be after start_s = {wind.start_s:g}"
                )
            self._before_end(f"wind.{i}.start_s", wind.start_s)
        for i, load in enumerate(self.loads):
            self._before_end(f"load.{i}.add_s", load.add_s)
            if load.remove_s is not None and load.remove_s <= load.add_s:
                raise _err(
                    f"load.{i}.remove_s", load.remove_s, f"must be after add_s = {load.add_s:g}"
                )

    def _before_end(self, key: str, time_s: float) -> None:
        """An event's start ``time_s`` [s] must fall inside the run."""
        if time_s >= self.duration_s:
            raise _err(
                key, time_s, f"must be before the end of the run (duration_s = {self.duration_s:g})"
            )
