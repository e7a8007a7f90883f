"""The targets of issue 9 for the designed controllers, in MuJoCo (pytest stability assertions).

Expected values and sources (beside each measured number in the assertion messages):

- designed_lqg: capture >= 5.6 deg at 15 V, ideal sensors (issue 9: 97 % of the 5.79 deg bound);
  >= 5.0 deg with the IMU and encoder; >= 2.0 deg with the 20 A limit. No controller can capture
  above the physical bounds: 5.795 deg at 15 V (nonlinear, full voltage held; the independent ODE
  solve of test_design.py) and 2.124 deg at 20 A (the torque bound asin(Km 20 / (B g))).
- designed_hinf_dpp: >= 4.5 deg at 15 V; >= 2.0 deg with the 20 A limit.
- every designed controller balances from 1 deg at 15 V at the 8 corners m1 +-30 %, h1 +-20 %,
  I1 +-30 %, and with a 5 kg payload at 0.3 m added at 1 s; no shipped scenario ends
  ``drifting`` with a designed controller and the IMU model on.

The default run has a fast subset (single runs at the targets and the bounds, the worst corner
and the payload); the full capture searches, every corner and every scenario are ``slow``.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from sbtwb_sim import controllers
from sbtwb_sim.capture import capture_angle, capture_config
from sbtwb_sim.design import current_limit_bound_deg, linear_capture_bound_deg
from sbtwb_sim.design.evaluate import capture, robust_cases
from sbtwb_sim.design.spec import load_spec
from sbtwb_sim.loop import simulate
from sbtwb_sim.paths import project_root
from sbtwb_sim.plant import BikeParameters

DESIGNED = ("designed_lqg", "designed_hinf", "designed_hinf_dpp")
NONLINEAR_BOUND_15V_DEG = 5.795  # issue 9 and test_design.py's independent ODE solve
SPEC = {
    "designed_lqg": "lqg_15v.toml",
    "designed_hinf": "hinf_15v.toml",
    "designed_hinf_dpp": "hinf_15v.toml",
}


def _spec(name: str):
    return load_spec(project_root() / "designs" / SPEC[name])


def _run(
    name: str,
    theta0: float,
    *,
    sensor: str = "ideal",
    current: float | None = None,
    params: BikeParameters | None = None,
) -> str:
    config = capture_config(theta0, 15.0, 10.0, sensor=sensor, current_limit_a=current)
    return simulate(config, controllers.load(name), name=name, params=params).outcome


# ---- fast subset


def test_lqg_balances_at_the_target_and_not_beyond_the_bound() -> None:
    assert _run("designed_lqg", 5.6) == "balanced"  # target 5.6 deg (issue 9)
    # above the nonlinear 15 V bound no controller can: a check of the loop against physics
    assert _run("designed_lqg", NONLINEAR_BOUND_15V_DEG + 0.05) != "balanced"


def test_lqg_with_imu_balances_at_the_target() -> None:
    assert _run("designed_lqg", 5.0, sensor="imu") == "balanced"  # target 5.0 deg


def test_lqg_with_current_limit_balances_at_the_target_and_not_beyond_the_bound() -> None:
    assert _run("designed_lqg", 2.0, current=20.0) == "balanced"  # target 2.0 deg
    bound = current_limit_bound_deg(current_a=20.0)  # 2.124 deg
    assert _run("designed_lqg", bound + 0.05, current=20.0) != "balanced"


def test_hinf_dpp_balances_at_the_target() -> None:
    assert controllers.load("designed_hinf_dpp").nstates <= 5
    assert _run("designed_hinf_dpp", 4.5) == "balanced"  # target 4.5 deg
    assert _run("designed_hinf_dpp", 2.0, current=20.0) == "balanced"  # target 2.0 deg at 20 A


@pytest.mark.parametrize("name", DESIGNED)
def test_robust_worst_corner_and_payload(name: str) -> None:
    cases = robust_cases(_spec(name))
    worst = next(c for c in cases if c.label == "m1 +30 %, h1 +20 %, I1 +30 %")
    payload = next(c for c in cases if c.payload)
    assert _run(name, 1.0, params=worst.params) == "balanced", worst.label
    r = _spec(name).robustness
    from sbtwb_sim.sim.config import LoadChange

    config = replace(
        capture_config(1.0, 15.0, 10.0),
        loads=(LoadChange(r.payload_kg, r.payload_height_m, r.payload_add_s),),
    )
    out = simulate(config, controllers.load(name), name=name).outcome
    assert out == "balanced", payload.label


# ---- slow: the full searches, every case, every scenario


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "sensor", "current", "target"),
    [
        ("designed_lqg", "ideal", None, 5.6),
        ("designed_lqg", "imu", None, 5.0),
        ("designed_lqg", "ideal", 20.0, 2.0),
        ("designed_hinf_dpp", "ideal", None, 4.5),
        ("designed_hinf_dpp", "ideal", 20.0, 2.0),
    ],
)
def test_capture_targets(name: str, sensor: str, current: float | None, target: float) -> None:
    res = capture_angle(
        controllers.load(name), name=name, supply_v=15.0, current_limit_a=current, sensor=sensor
    )
    bound = NONLINEAR_BOUND_15V_DEG if current is None else current_limit_bound_deg(current_a=20.0)
    assert res.monotonic, res.violations
    assert res.capture_angle_deg >= target, (
        f"{name} ({sensor}, {current} A): measured {res.capture_angle_deg:.3f} deg, target "
        f"{target} deg (issue 9), bound {bound:.3f} deg"
    )
    assert res.capture_angle_deg <= bound + res.resolution_deg


@pytest.mark.slow
@pytest.mark.parametrize("name", DESIGNED)
def test_robust_every_case(name: str) -> None:
    spec = _spec(name)
    from sbtwb_sim.design.evaluate import robust_runs

    runs = robust_runs(controllers.load(name), spec, name=name)
    bad = [r for r in runs if r["outcome"] != "balanced"]
    assert not bad, bad


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    # the H-infinity designs were `drifting` in side_wind and push_sweep at 8 N under the first
    # drift rule, which read a flywheel speed still decaying towards zero (10.9 -> 1.1 rad/s) as a
    # drift; the rule now also asks the measured end speed to move away from zero
    ["designed_lqg", "designed_hinf", "designed_hinf_dpp"],
)
def test_no_scenario_drifts_with_imu(name: str) -> None:
    from sbtwb_sim.sim.config import SensorConfig
    from sbtwb_sim.sim.scenario import available, load_scenario

    ctrl = controllers.load(name)
    drifting = []
    for sc_name in available():
        sc = load_scenario(sc_name)
        for v in sc.variants:
            config = v.config
            if config.loop.sensor.model != "imu":
                config = replace(config, sensor=replace(config.loop.sensor, model="imu"))
            assert isinstance(config.loop.sensor, SensorConfig)
            out = simulate(config, ctrl, name=name, params=sc.params).outcome
            if out == "drifting":
                drifting.append(f"{sc_name} {v.label}")
    assert not drifting


def test_capture_helper_uses_spec_supply() -> None:
    """The helper captures at the spec's supply: at 12 V and at 15 V the LQG design's capture
    angle is the linear bound of that supply (design.bounds, the saturated plant's recoverable
    set) to within the search's resolution, and the two bounds are further apart than that."""
    spec = _spec("designed_lqg")
    ctrl = controllers.load("designed_lqg")
    resolution = 0.25
    bounds = {v: linear_capture_bound_deg(spec.params, v) for v in (12.0, 15.0)}
    assert bounds[15.0] - bounds[12.0] > 2 * resolution
    for supply_v, bound in bounds.items():
        angle = capture(
            ctrl,
            replace(spec, supply_v=supply_v),
            name="x",
            resolution_deg=resolution,
            monotonic_checks=False,
        )
        assert abs(angle - bound) <= resolution, (supply_v, angle, bound)
