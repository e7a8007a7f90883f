"""Sensor models: signs against MuJoCo, the complementary filter, noise, quantisation, encoder."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from sbtwb_sim.physics.hinge import ModelIndex, load_model
from sbtwb_sim.sensors import (
    ACCEL_LSB_M_S2,
    GYRO_LSB_RAD_S,
    NOISE_CHANNELS,
    STARTUP_SAMPLES,
    ComplementaryImu,
    accel_tilt,
    encoder_counts,
    encoder_speed,
)
from sbtwb_sim.sim.config import SensorConfig

QUIET = SensorConfig(model="imu", gyro_noise_rad_s=0.0, gyro_bias_rad_s=0.0, accel_noise_m_s2=0.0)


@pytest.mark.parametrize("theta", [-0.3, -0.01, 0.0, 0.02, 0.4])
def test_accelerometer_and_gyro_signs_in_mujoco(theta: float) -> None:
    """At rest the accelerometer's tilt is the true tilt; the gyro's x reads -theta_dot."""
    m = load_model()
    d = mujoco.MjData(m)
    idx = ModelIndex(m)
    d.qpos[idx.tilt_qpos] = theta
    mujoco.mj_forward(m, d)
    # at rest (qvel = 0, ctrl = 0) the frame still accelerates under gravity: theta_ddot != 0,
    # which the accelerometer sees as r theta_ddot along y; remove it to isolate gravity
    r = m.site_pos[idx.imu_site][2]
    a_y = d.sensordata[idx.accel + 1] - r * d.qacc[idx.tilt_dof]
    a_z = d.sensordata[idx.accel + 2]
    assert accel_tilt(a_y, a_z) == pytest.approx(theta, abs=1e-12)
    d.qvel[idx.tilt_dof] = 0.7
    mujoco.mj_forward(m, d)
    assert d.sensordata[idx.gyro] == pytest.approx(-0.7, rel=1e-12)
    assert d.sensordata[idx.tilt_angle] == theta
    assert d.sensordata[idx.tilt_rate] == 0.7


def test_filter_starts_from_the_startup_calibration_and_tracks_a_static_tilt() -> None:
    """No noise: theta_hat[-1] is the quantised accelerometer tilt, and it stays there."""
    imu = ComplementaryImu(QUIET, 1e-3, 2000, seed=0)
    g = 9.81
    theta = 0.03
    a_y, a_z = -g * math.sin(theta), g * math.cos(theta)
    qy = round(a_y / ACCEL_LSB_M_S2) * ACCEL_LSB_M_S2
    qz = round(a_z / ACCEL_LSB_M_S2) * ACCEL_LSB_M_S2
    assert imu.initial_estimate(a_y, a_z) == pytest.approx(math.atan2(-qy, qz), abs=1e-15)
    first = imu.measure(0, 0.0, a_y, a_z)
    assert first == pytest.approx(math.atan2(-qy, qz), abs=1e-15)
    for k in range(1, 2000):
        est = imu.measure(k, 0.0, a_y, a_z)
    assert est == pytest.approx(theta, abs=2 * ACCEL_LSB_M_S2 / g)


def test_startup_calibration_averages_the_accelerometer_noise() -> None:
    """The start's error has the deviation of a mean of STARTUP_SAMPLES readings.

    Independent expectation: one reading's tilt error is ~ accel_noise / g (small angles, the
    y axis noise), so the mean of N readings has accel_noise / (g sqrt(N)); checked over 400
    seeds to 15 % (the sample deviation of 400 draws is within ~7 % at 2 sigma).
    """
    cfg = SensorConfig(model="imu")
    g, theta = 9.81, math.radians(0.5)
    a_y, a_z = -g * math.sin(theta), g * math.cos(theta)
    errors = [
        ComplementaryImu(cfg, 1e-3, 1, seed=s).initial_estimate(a_y, a_z) - theta
        for s in range(400)
    ]
    expected = cfg.accel_noise_m_s2 / (g * math.sqrt(STARTUP_SAMPLES))
    assert np.std(errors) == pytest.approx(expected, rel=0.15)
    assert abs(np.mean(errors)) < 4 * expected / math.sqrt(400) + ACCEL_LSB_M_S2 / g


def test_gyro_bias_gives_the_filters_steady_offset() -> None:
    """A constant bias b settles at alpha/(1 - alpha) T b = tau b of error (sign: -omega_x)."""
    tau, T, b = 0.5, 1e-3, 0.002
    cfg = SensorConfig(
        model="imu", gyro_noise_rad_s=0.0, gyro_bias_rad_s=b, accel_noise_m_s2=0.0,
        filter_time_constant_s=tau,
    )  # fmt: skip
    imu = ComplementaryImu(cfg, T, 10000, seed=0)
    for k in range(10000):  # 20 time constants
        est = imu.measure(k, 0.0, 0.0, 9.81)
    # the quantised bias is what the filter integrates
    b_q = round(b / GYRO_LSB_RAD_S) * GYRO_LSB_RAD_S
    alpha = tau / (tau + T)
    assert est == pytest.approx(-alpha / (1 - alpha) * T * b_q, rel=1e-6)


def test_gyro_is_trusted_at_high_frequency() -> None:
    """A tilt step seen only by the gyro (accelerometer still at 0) is kept, then fades with tau."""
    tau, T = 0.5, 1e-3
    imu = ComplementaryImu(QUIET, T, 2000, seed=0)
    imu.measure(0, 0.0, 0.0, 9.81)
    rate = 0.01 / T  # 0.01 rad in one sample
    after = imu.measure(1, -rate, 0.0, 9.81)
    assert after == pytest.approx(0.01 * tau / (tau + T), rel=1e-3)
    for k in range(2, 502):  # tau later: decayed to about exp(-1)
        est = imu.measure(k, 0.0, 0.0, 9.81)
    assert est / after == pytest.approx(math.exp(-1), rel=0.01)


def test_noise_is_seeded_and_has_the_configured_deviation() -> None:
    cfg = SensorConfig(model="imu")
    a = ComplementaryImu(cfg, 1e-3, 20000, seed=7)
    b = ComplementaryImu(cfg, 1e-3, 20000, seed=7)
    c = ComplementaryImu(cfg, 1e-3, 20000, seed=8)
    np.testing.assert_array_equal(a.gyro_noise, b.gyro_noise)
    np.testing.assert_array_equal(a.accel_noise, b.accel_noise)
    assert not np.array_equal(a.gyro_noise, c.gyro_noise)
    assert np.std(a.gyro_noise) == pytest.approx(cfg.gyro_noise_rad_s, rel=0.03)
    assert np.std(a.accel_noise, axis=0) == pytest.approx([cfg.accel_noise_m_s2] * 3, rel=0.03)
    assert abs(np.mean(a.gyro_noise)) < 4 * cfg.gyro_noise_rad_s / math.sqrt(20000)
    # the channels are independent streams, not one stream cut in pieces
    corr = np.corrcoef(a.gyro_noise, a.accel_noise[:, 1])[0, 1]
    assert abs(corr) < 4 / math.sqrt(20000)


def test_each_channel_draws_per_sample_from_its_own_stream() -> None:
    """Sample k's noise does not depend on the run's length or on another channel's settings."""
    cfg = SensorConfig(model="imu")
    short = ComplementaryImu(cfg, 1e-3, 1000, seed=3)
    long = ComplementaryImu(cfg, 1e-3, 2000, seed=3)
    np.testing.assert_array_equal(short.gyro_noise, long.gyro_noise[:1000])
    np.testing.assert_array_equal(short.accel_noise, long.accel_noise[:1000])
    np.testing.assert_array_equal(short.startup_noise, long.startup_noise)
    quiet_gyro = ComplementaryImu(replace(cfg, gyro_noise_rad_s=0.0), 1e-3, 1000, seed=3)
    np.testing.assert_array_equal(quiet_gyro.accel_noise, short.accel_noise)
    assert NOISE_CHANNELS == ("gyro", "accelerometer", "startup", "jitter", "missed")


def test_one_seed_gives_the_same_first_second_whatever_the_duration() -> None:
    """The issue's case: with one seed, 1 s and 2 s runs used to start 0.21 and 0.64 deg apart."""
    from sbtwb_sim import controllers
    from sbtwb_sim.loop import simulate
    from sbtwb_sim.sim.scenario import load_scenario

    base = load_scenario("sensor_noise").config
    R = controllers.load("paper_dpp4")
    one = simulate(replace(base, duration_s=1.0), R, name="x")
    two = simulate(replace(base, duration_s=2.0), R, name="x")
    n = one.time_s.size
    assert n == 1001 and two.time_s.size == 2001
    for key in ("tilt_rad", "tilt_measured_rad", "voltage_cmd_v", "voltage_applied_v"):
        np.testing.assert_array_equal(getattr(one, key), getattr(two, key)[:n], err_msg=key)


def test_readings_are_quantised_like_the_mpu6050() -> None:
    """With the filter fully on the accelerometer, the estimate is atan2 of quantised readings."""
    cfg = SensorConfig(model="imu", gyro_noise_rad_s=0.0, gyro_bias_rad_s=0.0, accel_noise_m_s2=0.0)
    imu = ComplementaryImu(cfg, 1e-3, 1, seed=0)
    a_y, a_z = -0.12345, 9.7
    est = imu.measure(0, 0.0, a_y, a_z)
    qy = round(a_y / ACCEL_LSB_M_S2) * ACCEL_LSB_M_S2
    qz = round(a_z / ACCEL_LSB_M_S2) * ACCEL_LSB_M_S2
    assert est == math.atan2(-qy, qz)
    assert est != math.atan2(-a_y, a_z)


def test_encoder_counts_and_speed() -> None:
    ppr, T = 100, 1e-3
    t = np.arange(3000) * T
    omega = 37.0
    angle = omega * t
    counts = encoder_counts(angle, ppr)
    assert counts.dtype == np.int64
    np.testing.assert_array_equal(counts, np.rint(angle * ppr / (2 * np.pi)))
    assert encoder_counts(np.array([0.0, 1e-6, -1e-6]), ppr).tolist() == [0, 0, 0]
    speed = encoder_speed(counts, ppr, T)
    one_count = 2 * np.pi / ppr / 0.02  # resolution of a 20 ms window
    assert np.all(np.abs(speed[20:] - omega) <= one_count + 1e-9)
    assert speed[0] == 0.0
    # the mean over a long stretch is much better than one count
    assert np.mean(speed[20:]) == pytest.approx(omega, abs=0.1 * one_count)
