"""How the balance loop runs: every loop default, defined once, and :class:`LoopSettings`.

The loop samples the sensors at ``loop_rate_hz``, runs the controller discretised by
``discretization``, applies the voltage (after ``delay_samples``) clipped to the supply
``+-supply_v`` and, with a motor driver's ``current_limit_a``, into the window around the
back-EMF that keeps ``|i| <= current_limit_a``; ``anti_windup`` says how the controller's state
follows the applied voltage. MuJoCo (``model``) steps every ``physics_dt_s``. ``sensor`` is what
the controller measures.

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
    "CURRENT_LIMIT_KEY",
    "DEFAULT_ANTI_WINDUP",
    "DISCRETIZATIONS",
    "LOOP_KEYS",
    "MODEL_KIND_NAMES",
    "PHYSICS_DT_TOLERANCE",
    "SENSOR_KEYS",
    "SENSOR_MODELS",
    "SUPPLY_V",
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

    def __post_init__(self) -> None:
        check_fields(self, LOOP_KEYS, "simulation")
        if not isinstance(self.sensor, SensorConfig):
            raise err(None, "sensor", self.sensor, "must be a SensorConfig")
        check_current_limit(self.current_limit_a)
        self.check_timing()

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
