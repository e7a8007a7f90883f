"""The simulator's own log of a run (``sbtwb run --log-csv``), through the sensor models.

The loop's IMU reads MuJoCo's gyro and accelerometer at the start of the last physics step of
each period (its reading at sample k is the state one physics step before ``t_k``, under the
voltage of sample k-1), and its noise is drawn from the run's seeded streams
(:mod:`sbtwb_sim.sensors`). The log repeats exactly that: from the recorded state at sample k-1,
one period of physics under the recorded voltage gives MuJoCo's readings of sample k, to which
the same noise, bias and quantisation are added as the run's IMU added. So the logged readings are
the ones the controller's IMU read (the filter run over them gives the run's measured tilt); the
encoder count is the run's. With the ideal sensor the readings are MuJoCo's, noise-free and not
quantised. The current is the run's ``current_a`` (the model's, no sensor noise).

Only the hinge model, without pushes, wind or payload changes (their forces are not recorded).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..errors import InputError
from ..physics.hinge import HingeModel
from ..plant import BikeParameters, bike_or_default
from ..sensors import ACCEL_LSB_M_S2, GYRO_LSB_RAD_S, ComplementaryImu, encoder_counts
from ..sim.config import SimConfig, loop_timing
from ..task.result import RunResult
from .logfile import Log

__all__ = ["check_loggable", "mujoco_readings", "run_log"]


def check_loggable(config: SimConfig, key: str = "log_csv") -> None:
    """Raise InputError unless a run of ``config`` can be logged (module docstring)."""
    if config.loop.model != "hinge":
        raise InputError("logs the hinge model only", key=key, value=config.loop.model)
    if config.pushes or config.winds or config.loads:
        raise InputError("cannot log a run with pushes, wind or payload changes", key=key)


def mujoco_readings(
    result: RunResult, config: SimConfig, params: BikeParameters | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo's noise-free gyro x, accelerometer y and z at every sample, as the loop's IMU read
    them (module docstring) [rad/s, m/s^2, m/s^2]."""
    p = bike_or_default(params)
    period, substeps, _ = loop_timing(config)
    model, (ix,) = HingeModel().build([p], [None])
    model.opt.timestep = config.loop.physics_dt_s
    model.site_pos[ix.imu_site] = (0.0, 0.0, float(config.loop.sensor.imu_height_m))
    data = mujoco.MjData(model)
    n = result.time_s.size
    phi = result.wheel_angle_rad
    if phi is None:
        raise InputError("the run recorded no flywheel angle", key="log_csv")
    out = np.zeros((n, 3))
    data.qpos[ix.tilt_qpos] = math.radians(config.theta0_deg)
    mujoco.mj_forward(model, data)
    sd = data.sensordata
    out[0] = sd[ix.gyro], sd[ix.accel + 1], sd[ix.accel + 2]
    for k in range(1, n):
        data.qpos[ix.tilt_qpos] = result.tilt_rad[k - 1]
        data.qvel[ix.tilt_dof] = result.tilt_rate_rad_s[k - 1]
        data.qpos[ix.wheel_qpos] = phi[k - 1]
        data.qvel[ix.wheel_dof] = result.wheel_speed_rad_s[k - 1]
        data.ctrl[ix.motor] = result.voltage_applied_v[k - 1]
        mujoco.mj_step(model, data, substeps)
        out[k] = sd[ix.gyro], sd[ix.accel + 1], sd[ix.accel + 2]
    del period
    return out[:, 0], out[:, 1], out[:, 2]


def _quantised(value: np.ndarray, lsb: float) -> np.ndarray:
    return np.rint(value * (1.0 / lsb)) * lsb


def run_log(result: RunResult, config: SimConfig, params: BikeParameters | None) -> Log:
    """The log of a simulated run (module docstring).

    Parameters
    ----------
    result : RunResult
        The run (``simulate`` of ``config`` with ``params``).
    config : SimConfig
        Its configuration (sensor model, noise, IMU height, loop timing).
    params : BikeParameters or None
        Its bicycle (Table I for None).
    """
    check_loggable(config)
    gyro, acc_y, acc_z = mujoco_readings(result, config, params)
    sensor = config.loop.sensor
    n = result.time_s.size
    if sensor.model == "imu":
        period, _, _ = loop_timing(config)
        imu = ComplementaryImu(sensor, period, n, result.seed)
        gyro = _quantised(gyro + imu.gyro_noise + imu.gyro_bias, GYRO_LSB_RAD_S)
        acc_y = _quantised(acc_y + imu.accel_noise[:, 1], ACCEL_LSB_M_S2)
        acc_z = _quantised(acc_z + imu.accel_noise[:, 2], ACCEL_LSB_M_S2)
    assert result.wheel_angle_rad is not None
    return Log(
        time_s=result.time_s.copy(),
        voltage_v=result.voltage_applied_v.copy(),
        gyro_x_rad_s=gyro,
        accel_y_m_s2=acc_y,
        accel_z_m_s2=acc_z,
        encoder=encoder_counts(result.wheel_angle_rad, sensor.encoder_ppr),
        current_a=result.current_a.copy(),
        encoder_ppr=int(sensor.encoder_ppr),
        imu_height_m=float(sensor.imu_height_m),
    )
