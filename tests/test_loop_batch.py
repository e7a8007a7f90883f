"""The batched kernel: a batch equals its single runs, and both equal the milestone-1 loop.

The reference is ``tests/reference_loop_m1.py``, the per-run loop of milestone 1 kept verbatim
for these tests only (the library has one loop, the kernel). Issue 10 asks for agreement within
1e-12 rad on every shipped scenario: the fast tests cover one scenario of each kind (push, wind,
payload, IMU, current limit, a sweep run as one batch); the slow one every shipped run.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from reference_loop_m1 import simulate as reference

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.sim.config import LoadChange, Push, SensorConfig, SimConfig
from sbtwb_sim.sim.scenario import available, load_scenario

TOL = 1e-12  # rad


def _same(a, b) -> None:
    assert a.outcome == b.outcome
    assert a.time_s.shape == b.time_s.shape
    np.testing.assert_allclose(a.tilt_rad, b.tilt_rad, rtol=0.0, atol=TOL)
    np.testing.assert_allclose(a.wheel_speed_rad_s, b.wheel_speed_rad_s, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.voltage_applied_v, b.voltage_applied_v, rtol=1e-9, atol=1e-9)
    assert a.physics_steps == b.physics_steps and a.fall_time_s == b.fall_time_s


def _mixed() -> tuple[list[SimConfig], list[BikeParameters]]:
    imu = SensorConfig(model="imu")
    base = SimConfig(duration_s=1.0, theta0_deg=0.5, settle_hold_s=0.2)
    configs = [
        base,
        dataclasses.replace(base, theta0_deg=-1.2, duration_s=0.6, anti_windup="none"),
        dataclasses.replace(base, theta0_deg=3.0),  # falls
        dataclasses.replace(base, supply_v=None, delay_samples=1),
        dataclasses.replace(
            base, pushes=(Push(0.2, 20.0, 0.05, 0.4),), anti_windup="back_calculation"
        ),
        dataclasses.replace(base, loads=(LoadChange(2.0, 0.4, 0.3, 0.7, 0.02),)),
        dataclasses.replace(base, sensor=imu, seed=3),
        dataclasses.replace(base, sensor=imu, seed=4, theta0_deg=0.2),
    ]
    params = [
        BikeParameters(),
        BikeParameters(m1=12.0, h1=0.17),
        BikeParameters(),
        BikeParameters(I1=0.16),
        BikeParameters(),
        BikeParameters(m2=4.2),
        BikeParameters(),
        BikeParameters(I2=0.035),
    ]
    for i, limit in ((4, 20.0), (5, 10.0)):  # the driver's current limit is a loop setting
        configs[i] = dataclasses.replace(
            configs[i], loop=dataclasses.replace(configs[i].loop, current_limit_a=limit)
        )
    return configs, params


def test_a_batch_is_its_single_runs() -> None:
    configs, params = _mixed()
    R = controllers.load("paper_dpp4")
    seen: list[float] = []
    batch = simulate_batch(configs, R, name="b", params=params, progress=seen.append)
    assert len(batch) == len(configs) and seen[-1] == 1.0 and seen == sorted(seen)
    outcomes = set()
    for cfg, bike, run in zip(configs, params, batch, strict=True):
        single = simulate(cfg, R, name="b", params=bike)
        _same(run, single)
        np.testing.assert_allclose(run.body_pos_m, single.body_pos_m, atol=1e-12)
        outcomes.add(run.outcome)
    assert {"fell", "balanced"} <= outcomes


@pytest.mark.parametrize("name", ["paper_dpp4", "designed_lqg"])
def test_a_run_is_bit_identical_in_a_batch_of_any_size(name: str) -> None:
    """Theory: the bicycles are independent, so a run must not depend on its neighbours; the
    kernel keeps that exactly (controller rows summed in one order, elementwise sensors).
    ``designed_lqg`` takes tilt, gyro and encoder signals (the IMU rows use all three)."""
    configs, params = _mixed()
    R = controllers.load(name)
    whole = simulate_batch(configs, R, name="b", params=params)
    threes = [
        run
        for i in range(0, len(configs), 3)
        for run in simulate_batch(configs[i : i + 3], R, name="b", params=params[i : i + 3])
    ]
    for i, (a, b) in enumerate(zip(whole, threes, strict=True)):
        single = simulate(configs[i], R, name="b", params=params[i])
        for other in (b, single):
            assert a.outcome == other.outcome
            for key in ("tilt_rad", "tilt_measured_rad", "wheel_speed_rad_s", "voltage_applied_v"):
                np.testing.assert_array_equal(getattr(a, key), getattr(other, key), err_msg=key)


def test_a_batch_is_the_milestone_1_loop() -> None:
    configs, params = _mixed()
    R = controllers.load("paper_r15")
    for cfg, bike, run in zip(
        configs, params, simulate_batch(configs, R, name="r", params=params), strict=True
    ):
        _same(run, reference(cfg, R, name="r", params=bike))


def test_groups_that_cannot_share_a_model() -> None:
    R = controllers.load("paper_dpp4")
    configs = [
        SimConfig(duration_s=0.3, settle_hold_s=0.1, loop_rate_hz=r) for r in (1000.0, 500.0)
    ]
    params = [BikeParameters(), BikeParameters(g=9.7)]
    runs = simulate_batch(configs * 2, R, name="g", params=params * 2)
    assert [r.time_s.size for r in runs] == [301, 151, 301, 151]
    with pytest.raises(InputError):
        simulate_batch(configs, R, name="g", params=params[:1])


def _runs(names: list[str]):
    for name in names:
        sc = load_scenario(name)
        for ctrl in sc.controllers:
            yield sc, ctrl


FAST = ["push", "side_wind", "load_change", "sensor_noise", "current_limit_20a", "initial_tilt_15v"]


@pytest.mark.parametrize(("name"), FAST)
def test_shipped_scenario_matches_the_milestone_1_loop(name: str) -> None:
    sc = load_scenario(name)
    ctrl = sc.controllers[-1]
    R = controllers.load(ctrl)
    (variant,) = sc.variants
    _same(
        simulate(variant.config, R, name=ctrl, params=sc.params),
        reference(variant.config, R, name=ctrl, params=sc.params),
    )


def test_a_sweep_as_one_batch_matches_the_milestone_1_loop() -> None:
    sc = load_scenario("push_sweep")
    R = controllers.load("paper_dpp4")
    configs = [v.config for v in sc.variants]
    for cfg, run in zip(configs, simulate_batch(configs, R, name="s"), strict=True):
        _same(run, reference(cfg, R, name="s"))


def _milestone_1(scenario: Any) -> bool:
    """Whether the milestone-1 loop (tests/reference_loop_m1.py) has every part ``scenario``
    uses."""
    loop = scenario.config.loop
    timing = (loop.sensor_delay_s, loop.jitter_s, loop.missed_sample_rate, loop.pwm_bits)
    return (
        loop.model == "hinge"
        and not scenario.config.faults
        and loop.battery is None
        and scenario.excitation is None
        and not any(timing)
        and loop.dead_band_v == 0.0
    )


@pytest.mark.slow
def test_every_shipped_run_matches_the_milestone_1_loop() -> None:
    """Every shipped hinge scenario the milestone-1 loop can run (it knows only the hinge model,
    and none of the faults, the battery, the excitation or the loop's timing and resolution; the
    wheels scenarios are checked batch-against-single in tests/test_campaign_wheels.py, the
    faults, the battery and the timing against their definitions in tests/test_faults.py,
    tests/test_battery.py and tests/test_loop_timing.py)."""
    hinge = [n for n in available() if _milestone_1(load_scenario(n))]
    assert 0 < len(hinge) < len(available())
    for sc, ctrl in _runs(hinge):
        R = controllers.load(ctrl)
        configs = [v.config for v in sc.variants]
        params = [sc.params or BikeParameters()] * len(configs)
        for cfg, run in zip(
            configs, simulate_batch(configs, R, name=ctrl, params=params), strict=True
        ):
            _same(run, reference(cfg, R, name=ctrl, params=sc.params))


def test_a_diverging_bicycle_leaves_the_others_alone() -> None:
    """MuJoCo's warning names the bicycle; that run ends, the others go on unchanged."""
    import control

    crazy = control.ss([], [], [], [[-1e12]])
    cfgs = [
        SimConfig(duration_s=0.5, theta0_deg=1.0, supply_v=15.0, settle_hold_s=0.1),
        SimConfig(duration_s=0.5, theta0_deg=1.0, supply_v=None, settle_hold_s=0.1),
    ]
    limited, unlimited = simulate_batch(cfgs, crazy, name="c")
    assert unlimited.outcome == "diverged" and unlimited.time_s.size == 1
    assert any("BADCTRL" in e.message for e in unlimited.events)
    assert limited.outcome != "diverged"
    _same(limited, simulate(cfgs[0], crazy, name="c"))
