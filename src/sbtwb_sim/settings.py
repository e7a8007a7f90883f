"""How the balance loop runs: every loop default, defined once, and :class:`LoopSettings`.

The loop samples the sensors at ``loop_rate_hz``, runs the controller discretised by
``discretization``, applies the voltage (after ``delay_samples``) clipped to the supply
``+-supply_v`` and, with a motor driver's ``current_limit_a``, into the window around the
back-EMF that keeps ``|i| <= current_limit_a``; ``anti_windup`` says how the controller's state
follows the applied voltage. MuJoCo (``model``) steps every ``physics_dt_s``. ``sensor`` is what
the controller measures.

The loop's timing and resolution (all off by default): the readings reach the controller
``sensor_delay_s`` old, plus a seeded sample-time jitter of up to ``jitter_s``; a seeded share
``missed_sample_rate`` of the samples is missed (the controller runs on the last reading); the
driver applies the voltage through a dead band of ``dead_band_v`` and a PWM of ``pwm_bits``
bits of the supply. ``battery`` (a :class:`BatteryConfig`) makes the supply a battery whose
terminal voltage sags with the current.

A scenario file writes these keys in ``[simulation]`` and ``[sensor]``, the current limit as
``[bike] current_limit_a`` (``scenarios/README.md``); errors name them that way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from .errors import InputError
from .schema import Key, check_fields, err

__all__ = [
    "ANTI_WINDUP",
    "BATTERY_KEYS",
    "CURRENT_LIMIT_KEY",
    "DEFAULT_ANTI_WINDUP",
    "DISCRETIZATIONS",
    "LOOP_KEYS",
    "MODEL_KIND_NAMES",
    "PHYSICS_DT_TOLERANCE",
    "SENSOR_KEYS",
    "SENSOR_MODELS",
    "SUPPLY_V",
    "BatteryConfig",
    "LoopSettings",
    "SensorConfig",
    "check_current_limit",
    "check_loop_rate",
    "check_supply",
]

SUPPLY_V = 15.0
"""The default supply limit [V]: the paper's 15 V motor."""

ANTI_WINDUP: tuple[str, ...] = ("none", "conditioning", "back_calculation")
"""The anti-windup schemes of the loop (:mod:`sbtwb_sim.discrete`)."""

DEFAULT_ANTI_WINDUP = "conditioning"
"""The loop's default anti-windup scheme: the state follows the voltage actually applied."""

DISCRETIZATIONS: tuple[str, ...] = ("tustin", "zoh")
"""How the continuous controller may be discretised at the loop rate."""

MODEL_KIND_NAMES: tuple[str, ...] = ("hinge", "wheels", "steer")
"""The MuJoCo model kinds ``[simulation] model`` accepts (:mod:`sbtwb_sim.physics` builds each)."""

SENSOR_MODELS: tuple[str, ...] = ("ideal", "imu")
"""The sensor models ``[sensor] model`` accepts."""

PHYSICS_DT_TOLERANCE = 1e-9
"""``physics_dt_s`` must divide the loop period to this relative tolerance."""

_F = "float"
#: The loop's keys of a scenario's ``[simulation]`` table, in the file format's order.
_RATE = Key("loop_rate_hz", _F, 1.0, 100_000.0)
_SUPPLY = Key("supply_v", "supply", 0.0, None, lo_open=True)
LOOP_KEYS: tuple[Key, ...] = (
    _RATE,
    Key("discretization", "choice", choices=DISCRETIZATIONS),
    Key("physics_dt_s", _F, 0.0, 0.01, lo_open=True),
    Key("delay_samples", "int", 0, 1),
    _SUPPLY,
    Key("anti_windup", "choice", choices=ANTI_WINDUP),
    Key("model", "choice", choices=MODEL_KIND_NAMES),
    Key("sensor_delay_s", _F, 0.0, 1.0),
    Key("jitter_s", _F, 0.0, 1.0),
    Key("missed_sample_rate", _F, 0.0, 1.0, hi_open=True),
    Key("pwm_bits", "int", 0, 32),
    Key("dead_band_v", _F, 0.0, 1000.0),
)

#: The keys of a scenario's ``[battery]`` table.
BATTERY_KEYS: tuple[Key, ...] = (
    Key("ocv_v", _F, 0.0, 10_000.0, lo_open=True, required=True),
    Key("empty_v", "optional_float", 0.0, 10_000.0, lo_open=True),
    Key("internal_resistance_ohm", _F, 0.0, 1000.0),
    Key("capacity_ah", _F, 0.0, 10_000.0, lo_open=True),
    Key("soc", _F, 0.0, 1.0),
)

#: The keys of a scenario's ``[sensor]`` table.
SENSOR_KEYS: tuple[Key, ...] = (
    Key("model", "choice", choices=SENSOR_MODELS),
    Key("gyro_noise_rad_s", _F, 0.0, 10.0),
    Key("gyro_bias_rad_s", _F, -10.0, 10.0),
    Key("accel_noise_m_s2", _F, 0.0, 100.0),
    Key("filter_time_constant_s", _F, 0.0, 100.0, lo_open=True),
    Key("encoder_ppr", "int", 1, 1_000_000),
    Key("imu_height_m", _F, 0.0, 2.0),
)

CURRENT_LIMIT_KEY = "bike.current_limit_a"
"""Where a scenario file writes the driver's current limit."""


def check_loop_rate(value: Any, key: str = "simulation.loop_rate_hz") -> float:
    """A loop rate [Hz], checked as a scenario's ``loop_rate_hz`` is (the same range).

    Raises
    ------
    InputError
        Naming ``key`` and the value.
    """
    return float(_RATE.check(value, key))


def check_supply(
    value: Any, key: str = "simulation.supply_v", *, unlimited: bool = True
) -> float | None:
    """A supply limit [V]: a positive number, or None / ``inf`` for the unlimited supply.

    With ``unlimited=False`` the supply must be a finite positive number (a bound the exported
    code clamps to, a design's supply).

    Raises
    ------
    InputError
        Naming ``key`` and the value.
    """
    if unlimited:
        return _SUPPLY.check(value, key)
    return float(_finite_positive(value, key))


def check_current_limit(value: Any, key: str = CURRENT_LIMIT_KEY) -> float | None:
    """A motor driver's current limit [A]: a finite positive number, or None (no limit)."""
    if value is None:
        return None
    return _finite_positive(value, key)


def _finite_positive(value: Any, key: str) -> float:
    """``value`` when it is a finite positive number (not a bool), else an InputError."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError("must be a number", key=key, value=value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError("must be finite and positive", key=key, value=value)
    return value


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
        check_fields(self, SENSOR_KEYS, "sensor")


@dataclass(frozen=True)
class BatteryConfig:
    """A battery as the driver's supply: the terminal voltage sags with the current.

    The open-circuit voltage is linear in the state of charge s,
    ``E(s) = empty_v + (ocv_v - empty_v) s`` (flat at ``ocv_v`` when ``empty_v`` is None). At
    full duty the battery (internal resistance R_b) and the winding (R) are in series, so the
    supply of a sample is ``(E R + R_b e_b) / (R + R_b)`` for a positive voltage and
    ``-(E R - R_b e_b) / (R + R_b)`` for a negative one, at the back-EMF e_b; the charge each
    period draws lowers s (:mod:`sbtwb_sim.physics.drive`).

    Attributes
    ----------
    ocv_v : float
        Open-circuit voltage at full charge [V].
    empty_v : float or None
        Open-circuit voltage at zero charge [V]; None: flat, ``ocv_v`` at every charge.
    internal_resistance_ohm : float
        Internal resistance R_b [ohm].
    capacity_ah : float
        Capacity [A h].
    soc : float
        State of charge at the start, 0 to 1.
    """

    ocv_v: float = SUPPLY_V
    empty_v: float | None = None
    internal_resistance_ohm: float = 0.0
    capacity_ah: float = 2.2
    soc: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self, BATTERY_KEYS, "battery")
        if self.empty_v is not None and self.empty_v > self.ocv_v:
            raise err(
                None, "battery.empty_v", self.empty_v, f"must not exceed ocv_v = {self.ocv_v:g}"
            )

    def open_circuit_v(self, soc: float) -> float:
        """The open-circuit voltage E [V] at a state of charge (0 to 1)."""
        if self.empty_v is None:
            return self.ocv_v
        return self.empty_v + (self.ocv_v - self.empty_v) * soc


@dataclass(frozen=True)
class LoopSettings:
    """How the loop runs: rate, discretisation, delay, actuator limits, anti-windup, model, sensors.

    Attributes
    ----------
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
        (:mod:`sbtwb_sim.discrete`); ``"none"`` updates it as if the command were applied.
    model : str
        The MuJoCo model kind (``"hinge"``: the bicycle on a hinge at the contact line;
        ``"wheels"``: on two wheels on a floor; ``"steer"``: on two wheels, the front one
        steerable).
    sensor : SensorConfig
        Sensor models.
    current_limit_a : float or None
        The motor driver's current limit I_max [A]; None (the default) drives Table I's motor
        without one. The loop clamps the applied voltage into
        ``[a K phi_dot - R I_max, a K phi_dot + R I_max]``.
    sensor_delay_s : float
        The age of the readings the controller gets [s] (0: the sample's own); a delay between
        samples is interpolated linearly between the two recorded readings around it.
    jitter_s : float
        Sample-time jitter [s]: each sample's reading is late by a seeded uniform draw from
        ``[0, jitter_s]`` more (0: none).
    missed_sample_rate : float
        The share of samples (seeded, independent per sample) whose new reading is lost: the
        controller runs on the last reading it got (0: none).
    pwm_bits : int
        The driver's PWM resolution: the applied voltage is rounded to ``supply / 2**pwm_bits``
        steps of the present supply (0: continuous).
    dead_band_v : float
        The driver's dead band d [V]: ``|U| <= d`` gives 0 V, a larger one ``U - d sign(U)``
        (0: none).
    battery : BatteryConfig or None
        The supply is this battery (its terminal voltage every sample) instead of the ideal
        ``supply_v``, which must then equal the battery's ``ocv_v``.
    """

    loop_rate_hz: float = 1000.0
    discretization: Literal["tustin", "zoh"] = "tustin"
    physics_dt_s: float = 0.0005
    delay_samples: int = 0
    supply_v: float | None = SUPPLY_V
    anti_windup: str = DEFAULT_ANTI_WINDUP
    model: str = "hinge"
    sensor: SensorConfig = field(default_factory=SensorConfig)
    current_limit_a: float | None = None
    sensor_delay_s: float = 0.0
    jitter_s: float = 0.0
    missed_sample_rate: float = 0.0
    pwm_bits: int = 0
    dead_band_v: float = 0.0
    battery: BatteryConfig | None = None

    def __post_init__(self) -> None:
        check_fields(self, LOOP_KEYS, "simulation")
        if not isinstance(self.sensor, SensorConfig):
            raise err(None, "sensor", self.sensor, "must be a SensorConfig")
        check_current_limit(self.current_limit_a)
        self.check_timing()
        self._check_drive()

    def _check_drive(self) -> None:
        """A battery is the supply; a PWM needs a bounded supply."""
        if self.battery is not None:
            if not isinstance(self.battery, BatteryConfig):
                raise err(None, "battery", self.battery, "must be a BatteryConfig")
            if self.supply_v != self.battery.ocv_v:
                raise err(
                    None,
                    "simulation.supply_v",
                    self.supply_v,
                    f"must equal battery.ocv_v = {self.battery.ocv_v:g} (the battery is the "
                    "supply)",
                )
        if self.pwm_bits and self.supply_v is None:
            raise err(None, "simulation.pwm_bits", self.pwm_bits, "needs a bounded supply_v")

    @property
    def timing_active(self) -> bool:
        """Some reading is delayed, jittered or missed."""
        return bool(self.sensor_delay_s or self.jitter_s or self.missed_sample_rate)

    def check_timing(self) -> None:
        """``physics_dt_s`` must divide the loop period (to :data:`PHYSICS_DT_TOLERANCE`)."""
        period = 1.0 / self.loop_rate_hz
        sub = round(period / self.physics_dt_s)
        if sub < 1 or abs(sub * self.physics_dt_s - period) > PHYSICS_DT_TOLERANCE * period:
            raise err(
                None,
                "simulation.physics_dt_s",
                self.physics_dt_s,
                f"must divide the loop period 1/loop_rate_hz = {period:g} s exactly "
                f"(to a relative {PHYSICS_DT_TOLERANCE:g})",
            )
