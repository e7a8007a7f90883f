"""The drift rule: a persistent flywheel acceleration, not a transient extrapolated over an hour.

Expected values come from the physics of the rule (task/outcome.py's docstring): a speed settling
exponentially to a constant has a decaying acceleration and is not a drift, whatever its end
value; a steady torque (a constant acceleration) is, with the time to the back-EMF limit of a
constant acceleration, ``(w_max - |w_end|) / |a|``.
"""

from __future__ import annotations

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.capture import capture_config
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.task.outcome import DRIFT_HORIZON_S, drift

T = np.arange(10001) * 1e-3  # a 10 s run at 1 kHz [s]
LIMIT = 356.0  # [rad/s]


def _filtered_noise(sigma: float, tau: float, seed: int) -> np.ndarray:
    """First-order low-pass white noise of standard deviation about ``sigma`` [rad/s]."""
    rng = np.random.default_rng(seed)
    alpha = np.exp(-1e-3 / tau)
    out = np.zeros_like(T)
    for k in range(1, T.size):
        out[k] = alpha * out[k - 1] + np.sqrt(1 - alpha**2) * sigma * rng.standard_normal()
    return out


def test_a_speed_settling_to_a_constant_is_not_a_drift() -> None:
    # the review's shape: a speed rising from -8 rad/s to settle at 1.5 rad/s (time constant
    # 1.5 s): a line fitted to the last half ends 1.6 rad/s and rises, yet nothing drifts
    settling = 1.5 - 9.5 * np.exp(-T / 1.5)
    assert drift(T, settling, LIMIT)[0] is None
    assert drift(T, settling + _filtered_noise(0.05, 0.05, 1), LIMIT)[0] is None
    # settling from above and from below zero, noise-free
    assert drift(T, -1.5 + 9.5 * np.exp(-T / 1.5), LIMIT)[0] is None


@pytest.mark.parametrize("accel", [0.69, -0.69, 0.2])
def test_a_steady_acceleration_is_a_drift(accel: float) -> None:
    speed = 0.3 * np.sign(accel) + accel * T + _filtered_noise(0.05, 0.05, 2)
    to_limit, slope = drift(T, speed, LIMIT)
    # the noise (about 50 independent values over the late 2.5 s) leaves the slope a standard
    # error of about 0.01 rad/s^2
    assert slope == pytest.approx(accel, abs=0.03)
    end = abs(0.3 + abs(accel) * T[-1])
    assert to_limit == pytest.approx((LIMIT - end) / abs(accel), rel=0.15)


def test_an_acceleration_lost_in_the_noise_is_not_a_drift() -> None:
    # 0.01 rad/s^2 over the late 2.5 s is 0.025 rad/s, half the noise's deviation
    assert drift(T, 0.5 + 0.01 * T + _filtered_noise(0.05, 0.05, 3), LIMIT)[0] is None
    # the same acceleration without noise is a drift, but one that takes longer than the horizon
    quiet = drift(T, 0.5 + 0.01 * T, LIMIT)[0]
    assert quiet is not None and quiet > DRIFT_HORIZON_S


def test_the_review_starts_end_balanced() -> None:
    """designed_lqg with the IMU model from -4.0, -5.0 and -5.5 deg, 10 s (the capture's trial)."""
    configs = [capture_config(theta0, 15.0, 10.0, sensor="imu") for theta0 in (-4.0, -5.0, -5.5)]
    runs = simulate_batch(configs, controllers.load("designed_lqg"), name="designed_lqg")
    assert [r.outcome for r in runs] == ["balanced"] * 3


@pytest.mark.slow
def test_the_review_long_run_ends_balanced_near_its_speed() -> None:
    run = simulate(
        capture_config(-5.0, 15.0, 60.0, sensor="imu"),
        controllers.load("designed_lqg"),
        name="designed_lqg",
    )
    assert run.outcome == "balanced"
    assert np.mean(run.wheel_speed_rad_s[-5000:]) == pytest.approx(1.50, abs=0.1)
