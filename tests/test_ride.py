"""Riding the steerable bicycle: the [ride] table, the turn's kinematics, the loop's hooks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.riding import RideSettings, lean_for_turn, steer_for_turn
from sbtwb_sim.riding.steering import RideLaw, radius_for_steer
from sbtwb_sim.sim.scenario import load_scenario, parse_scenario
from sbtwb_sim.validation.wheels import wheels_config
from sbtwb_sim.wheel_parameters import WheelParameters

_HEAD = {"scenario": {"name": "t", "controllers": ["paper_dpp4"]}}


def _steer_config(ride: RideSettings, speed: float = 2.0, duration: float = 0.6):
    base = replace(wheels_config(), model="steer", duration_s=duration, settle_hold_s=0.2)
    return replace(base, wheels=WheelParameters(forward_speed_m_s=speed), ride=ride)


def test_the_turn_kinematics_against_the_geometry():
    # a wheelbase w on a circle of radius R: the front wheel's track turns by atan(w / R)
    # (rear axle on the radius); the steer axis tilted lam turns it by atan(tan(delta) cos(lam))
    w, lam, radius = 0.79, math.pi / 10, 5.0
    delta = steer_for_turn(radius, w, lam)
    assert math.atan(math.tan(delta) * math.cos(lam)) == pytest.approx(math.atan(w / radius))
    assert radius_for_steer(delta, w, lam) == pytest.approx(radius)
    assert steer_for_turn(-radius, w, lam) == pytest.approx(-delta)
    # the steady lean of a point mass: centripetal v^2/R against g
    lean = float(lean_for_turn(2.0, radius, 9.81))
    assert math.tan(lean) == pytest.approx(4.0 / (9.81 * 5.0))
    assert float(lean_for_turn(2.0, 0.0, 9.81)) == 0.0


def test_the_steering_law_places_the_point_mass_lean_poles():
    # h theta'' = g theta - (v^2 cos(lam) / w) delta with delta = k_th theta + k_r theta':
    # the closed loop's roots must be those of s^2 + 2 zeta omega s + omega^2
    ride = RideSettings(steering="lean", steer_frequency_hz=1.2, steer_damping=0.6)
    w, h, lam, g, v = 0.79, 0.4, math.pi / 10, 9.81, 4.0
    law = RideLaw([ride], [v], [w], [h], lam, g)
    k_th = law.steer(10.0, np.array([1e-3]), np.array([0.0]), np.array([v]), np.ones(1))[0] / 1e-3
    k_r = law.steer(10.0, np.array([0.0]), np.array([1e-3]), np.array([v]), np.ones(1))[0] / 1e-3
    b = v * v * math.cos(lam) / w
    roots = np.roots([h, b * k_r, b * k_th - g])
    omega = 2 * math.pi * 1.2
    expected = np.roots([1.0, 2 * 0.6 * omega, omega**2])
    np.testing.assert_allclose(np.sort_complex(roots), np.sort_complex(expected), rtol=1e-9)


def test_the_speed_profile_and_the_handover_share():
    ride = RideSettings(speed_change_s=1.0, final_speed_m_s=0.0, speed_ramp_s=2.0)
    law = RideLaw([ride], [3.0], [0.79], [0.4], 0.3, 9.81)
    assert [float(law.speed(t)[0]) for t in (0.5, 2.0, 3.0, 5.0)] == [3.0, 1.5, 0.0, 0.0]
    hand = RideSettings(steering="handover", handover_speed_m_s=2.5)
    law = RideLaw([hand] * 3, [2.0] * 3, [0.79] * 3, [0.4] * 3, 0.3, 9.81)
    np.testing.assert_array_equal(law.steering_share(np.array([0.5, 2.5, 4.0])), [0, 1, 1])
    np.testing.assert_array_equal(law.flywheel_share(np.array([0.5, 2.5, 4.0])), [1, 0, 0])


def test_a_ride_table_needs_the_steer_model():
    raw = {**_HEAD, "simulation": {"model": "wheels"}, "ride": {"turn_radius_m": 5.0}}
    with pytest.raises(InputError, match=r"simulation\.model"):
        parse_scenario(raw, file="x.toml")
    raw = {**_HEAD, "simulation": {"model": "steer"}, "ride": {"steering": "fast"}}
    with pytest.raises(InputError, match=r"x.toml.*ride.steering.*fast"):
        parse_scenario(raw, file="x.toml")
    raw = {**_HEAD, "simulation": {"model": "steer"}, "ride": {"handover_speed_m_s": 0}}
    with pytest.raises(InputError, match=r"ride\.handover_speed_m_s"):
        parse_scenario(raw, file="x.toml")
    both = {"steer_deg": 5.0, "turn_radius_m": 5.0}
    raw = {**_HEAD, "simulation": {"model": "steer"}, "ride": both}
    with pytest.raises(InputError, match=r"ride\.steer_deg"):
        parse_scenario(raw, file="x.toml")
    raw = {**_HEAD, "simulation": {"model": "steer"}, "ride": {"spin": 1}}
    with pytest.raises(InputError, match="spin"):
        parse_scenario(raw, file="x.toml")


def test_the_turn_scenario_parses_to_its_ride():
    ride = load_scenario("ride_turn_5m_2ms").config.ride
    assert ride.turn_radius_m == 5.0 and ride.steering == "hold" and ride.active


def test_the_loop_steers_to_the_target_and_records_it():
    ctrl = controllers.load("paper_dpp4")
    run = simulate(_steer_config(RideSettings(steer_deg=5.0)), ctrl, name="paper_dpp4")
    assert run.steer_rad is not None and run.lean_ref_rad is not None
    assert run.steer_rad.shape == run.time_s.shape
    # the servo (kp 20 N m/rad, 2 N m) reaches the 5 deg target within a few tenths of a second,
    # off by the front frame's torque over kp (a few tenths of a N m: < 1 deg)
    assert math.degrees(run.steer_rad[-1]) == pytest.approx(5.0, abs=1.0)
    # the lean reference is the turn's of that steer angle, atan(v^2 / (g R))
    radius = radius_for_steer(math.radians(5.0), 0.79, math.pi / 10)
    assert run.lean_ref_rad[-1] == pytest.approx(math.atan(4.0 / (9.81 * radius)), rel=1e-9)
    straight = simulate(_steer_config(RideSettings()), ctrl, name="paper_dpp4")
    assert straight.steer_rad is None and straight.lean_ref_rad is None


def test_stopping_brakes_the_bicycle():
    ride = RideSettings(speed_change_s=0.0, final_speed_m_s=0.0, speed_ramp_s=0.3)
    run = simulate(_steer_config(ride, speed=1.0, duration=0.8), controllers.load("paper_dpp4"),
                   name="paper_dpp4")  # fmt: skip
    x = run.body_pos_m[:, run.body_names.index("frame"), 0]
    assert abs(x[-1] - x[-50]) < 0.01  # at rest for the last 50 ms (< 0.2 m/s mean)
    assert x[-1] < 1.0 * 0.8  # stopped before it rolled the whole way at 1 m/s


def test_a_batch_of_rides_equals_single_runs():
    configs = [
        _steer_config(RideSettings(steer_deg=4.0)),
        _steer_config(RideSettings()),
        _steer_config(RideSettings(steering="lean", turn_radius_m=-6.0), speed=3.0),
    ]
    ctrl = controllers.load("paper_dpp4")
    together = simulate_batch(configs, ctrl, name="paper_dpp4")
    for cfg, run in zip(configs, together, strict=True):
        alone = simulate(cfg, ctrl, name="paper_dpp4")
        np.testing.assert_allclose(run.tilt_rad, alone.tilt_rad, rtol=0.0, atol=1e-12)
        if alone.steer_rad is not None:
            np.testing.assert_allclose(run.steer_rad, alone.steer_rad, rtol=0.0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["ride_turn_5m_2ms", "ride_turn_5m_2ms_steer", "ride_stop", "ride_handover"]
)
def test_the_new_riding_scenarios_balance_and_do_not_drift(name):
    scenario = load_scenario(name)
    for controller in scenario.controllers:
        run = simulate(scenario.config, controllers.load(controller), name=controller)
        assert run.outcome == "balanced", (controller, run.outcome)  # not "drifting"
        if name.startswith("ride_turn_5m_2ms"):
            # the steady lean of the turn, atan(v^2 / (g R)) (v = 2 m/s, R = 5 m), within 0.5 deg
            last = run.time_s >= run.time_s[-1] - 2.0
            lean = math.degrees(float(np.mean(run.tilt_rad[last])))
            assert lean == pytest.approx(math.degrees(math.atan(4.0 / (9.81 * 5.0))), abs=0.5)
            assert np.ptp(run.tilt_rad[last]) < math.radians(0.05)  # steady


def test_a_ride_survives_the_campaign_tables():
    # campaigns rebuild each draw's config from config_tables (sim.scenario)
    from sbtwb_sim.sim.scenario import build_config, config_tables

    config = load_scenario("ride_handover").config
    assert build_config(config_tables(config)) == config


@pytest.mark.slow
def test_a_flywheel_held_off_the_turns_equilibrium_drifts():
    # without the balance-point trim the reference is the point mass's lean, not the bicycle's:
    # the flywheel must keep supplying the difference and keeps accelerating
    config = load_scenario("ride_turn_5m_2ms").config
    untrimmed = replace(config, ride=replace(config.ride, lean_trim_rad_per_rad_s=0.0))
    run = simulate(untrimmed, controllers.load("paper_dpp4"), name="paper_dpp4")
    assert run.outcome == "drifting"
