"""The loop's timing and resolution: sensor delay, jitter, missed samples, PWM, dead band.

Expected values from their definitions: a linear signal read ``d`` late is ``y(t - d)``
exactly under linear interpolation; a delayed loop's commands are python-control's forced
response of the discrete controller to the delayed tilt error; missed samples are Bernoulli
draws (a binomial bound on their share); a PWM's voltages are whole multiples of its step; a
dead band is the classical dead zone of the command.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate
from sbtwb_sim.sensors import ReadingPath
from sbtwb_sim.sim.config import SimConfig
from sbtwb_sim.sim.scenario import parse_scenario

T = 0.001


def _path(delay: float, jitter: float = 0.0, rate: float = 0.0, seed: int = 5, n: int = 200):
    return ReadingPath([delay], [jitter], [rate], [seed], n, T, 1)


def _feed(path: ReadingPath, signal: np.ndarray) -> np.ndarray:
    out = np.empty(signal.size)
    for k, value in enumerate(signal):
        y = np.array([[value]])
        path(k, y)
        out[k] = y[0, 0]
    return out


def test_a_linear_signal_arrives_exactly_delay_late() -> None:
    t = np.arange(200) * T
    y = 3.0 + 2.0 * t
    delay = 2.3 * T
    out = _feed(_path(delay), y)
    expected = 3.0 + 2.0 * np.maximum(t - delay, 0.0)  # before the start: the first reading
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


def test_jitter_is_seeded_and_bounded() -> None:
    t = np.arange(200) * T
    y = 2.0 * t
    a, b = _feed(_path(0.0, 0.8 * T), y), _feed(_path(0.0, 0.8 * T), y)
    np.testing.assert_array_equal(a, b)
    other = _feed(_path(0.0, 0.8 * T, seed=6), y)
    assert np.any(other != a)
    age = (y[1:] - a[1:]) / 2.0
    assert np.all(age >= -1e-15) and np.all(age <= 0.8 * T + 1e-15)
    assert np.ptp(age) > 0.5 * T


def test_missed_samples_hold_the_last_reading_at_the_rate() -> None:
    n, p = 5_000, 0.1
    out = _feed(_path(0.0, rate=p, n=n), np.arange(n, dtype=float))
    held = out[1:] == out[:-1]
    sigma = math.sqrt(n * p * (1 - p))
    assert abs(held.sum() - n * p) < 5 * sigma
    assert np.all(out[1:][~held] == np.arange(1, n)[~held])


def test_the_delayed_loop_runs_the_controller_on_the_delayed_tilt() -> None:
    m = 3
    config = SimConfig(
        duration_s=0.08, theta0_deg=0.3, supply_v=None, sensor_delay_s=m * T, settle_hold_s=0.0
    )
    run = simulate(config, controllers.load("paper_dpp4"), name="dpp4")
    tilt = run.tilt_rad
    delayed = np.concatenate((np.full(m, tilt[0]), tilt[:-m]))
    discrete = control.sample_system(controllers.load("paper_dpp4"), T, method="tustin")
    expected = control.forced_response(discrete, run.time_s, -delayed).outputs
    np.testing.assert_allclose(run.voltage_cmd_v, np.ravel(expected), rtol=1e-9, atol=1e-9)


def test_pwm_voltages_are_whole_steps_of_the_supply() -> None:
    config = SimConfig(duration_s=0.2, theta0_deg=0.5, pwm_bits=8, settle_hold_s=0.0)
    run = simulate(config, controllers.load("paper_dpp4"), name="dpp4")
    steps = run.voltage_applied_v / (15.0 / 256)
    np.testing.assert_allclose(steps, np.rint(steps), rtol=0, atol=1e-9)
    assert np.unique(np.rint(steps)).size > 20


def test_dead_band_is_the_dead_zone_of_the_command() -> None:
    d = 0.8
    config = SimConfig(
        duration_s=0.3, theta0_deg=0.2, supply_v=None, dead_band_v=d, settle_hold_s=0.0
    )
    run = simulate(config, controllers.load("paper_dpp4"), name="dpp4")
    u = run.voltage_cmd_v
    expected = np.where(np.abs(u) <= d, 0.0, u - d * np.sign(u))
    np.testing.assert_array_equal(run.voltage_applied_v, expected)
    assert np.any(run.voltage_applied_v == 0.0) and np.any(run.voltage_applied_v != 0.0)


def test_timing_keys_in_a_scenario_and_their_checks() -> None:
    raw = {
        "scenario": {"controllers": ["paper_dpp4"]},
        "simulation": {
            "sensor_delay_s": 0.002,
            "jitter_s": 0.0005,
            "missed_sample_rate": 0.01,
            "pwm_bits": 10,
            "dead_band_v": 0.3,
        },
    }
    loop = parse_scenario(raw).config.loop
    assert (loop.sensor_delay_s, loop.jitter_s, loop.missed_sample_rate) == (0.002, 0.0005, 0.01)
    assert (loop.pwm_bits, loop.dead_band_v) == (10, 0.3)
    with pytest.raises(InputError, match=r"simulation\.pwm_bits"):
        SimConfig(supply_v=None, pwm_bits=8)
    with pytest.raises(InputError, match=r"simulation\.missed_sample_rate"):
        SimConfig(missed_sample_rate=1.0)
    raw["simulation"]["sensor_delay_s"] = -0.1
    with pytest.raises(InputError, match=r"simulation\.sensor_delay_s"):
        parse_scenario(raw, file="x.toml")


def test_the_imu_reading_age_is_the_delay_whatever_the_physics_step() -> None:
    """MuJoCo's IMU readings are one physics step old; with a delay of at least that step the
    loop delays them by the rest, so the reading age no longer depends on the step and the runs
    converge as the step shrinks (at first order: a reading one whole period old sits on the
    voltage's switch, where the accelerometer's tangential term jumps), while without the delay
    the reading age is the step itself and the runs differ by more."""
    from dataclasses import replace

    from sbtwb_sim.settings import SensorConfig

    quiet = SensorConfig("imu", 0.0, 0.0, 0.0)
    base = SimConfig(duration_s=0.3, theta0_deg=0.4, sensor=quiet, settle_hold_s=0.0)

    def tilt(dt: float, d: float) -> np.ndarray:
        config = replace(base, loop=replace(base.loop, physics_dt_s=dt, sensor_delay_s=d))
        return simulate(config, controllers.load("paper_dpp4"), name="dpp4").tilt_rad

    def nrms(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sqrt(np.mean((a - b) ** 2)) / np.max(np.abs(b)))

    half, quarter, whole = tilt(0.0005, 0.001), tilt(0.00025, 0.001), tilt(0.001, 0.001)
    explicit, finer = nrms(whole, half), nrms(half, quarter)
    implicit = nrms(tilt(0.001, 0.0), tilt(0.0005, 0.0))
    assert finer < 0.6 * explicit < 0.6 * implicit / 2


def test_a_campaign_samples_the_timing_keys(tmp_path) -> None:
    (tmp_path / "base.toml").write_text(
        '[scenario]\ncontrollers = ["paper_dpp4"]\n[simulation]\nduration_s = 1.0\n'
    )
    (tmp_path / "c.toml").write_text(
        '[campaign]\nname = "t"\nscenario = "base.toml"\ncontrollers = ["paper_dpp4"]\n'
        "samples = 4\n[distributions]\n"
        '"simulation.sensor_delay_s" = { dist = "uniform", low = 0.001, high = 0.02 }\n'
        '"simulation.jitter_s" = { dist = "uniform", low = 0.0, high = 0.0005 }\n'
        '"simulation.missed_sample_rate" = { dist = "uniform", low = 0.0, high = 0.05 }\n'
        '"simulation.pwm_bits" = { dist = "choice", values = [8, 12] }\n'
        '"simulation.dead_band_v" = { dist = "uniform", low = 0.0, high = 0.5 }\n'
    )
    from sbtwb_sim.campaign.sampling import draw
    from sbtwb_sim.campaign.spec import load_campaign

    samples = draw(load_campaign(tmp_path / "c.toml"))
    for i, config in enumerate(samples.configs):
        assert config.loop.sensor_delay_s == samples.values["simulation.sensor_delay_s"][i]
        assert 0.001 <= config.loop.sensor_delay_s <= 0.02
        assert config.loop.pwm_bits in (8, 12) and 0.0 <= config.loop.dead_band_v <= 0.5
