"""What one simulated experiment is: the typed form of a scenario file (``scenarios/README.md``).

Sign convention: theta > 0 is the tilt the paper calls positive. A disturbance force with
``force_n > 0`` pushes the frame towards larger theta; a payload ``offset_m > 0`` sits on the side
of positive theta and adds a lean torque towards it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["LoadChange", "Push", "SensorConfig", "SimConfig", "Wind"]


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
    sensor: SensorConfig = field(default_factory=SensorConfig)
    fall_limit_deg: float = 30.0
    settle_band_deg: float = 0.1
    settle_hold_s: float = 0.5
    seed: int = 0
    pushes: tuple[Push, ...] = ()
    winds: tuple[Wind, ...] = ()
    loads: tuple[LoadChange, ...] = ()
