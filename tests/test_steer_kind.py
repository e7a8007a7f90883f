"""The ``steer`` model kind: the paper's flywheel bicycle with a steerable front, in the loop."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.physics import registry
from sbtwb_sim.physics.kind import MODEL_KIND_NAMES, ModelKind
from sbtwb_sim.physics.steer_flywheel import SteerableIndex, SteerGeometry, load_steerable_model
from sbtwb_sim.physics.steer_kind import SteerModel
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.validation.linear import normalized_rms_error
from sbtwb_sim.validation.wheels import wheels_config
from sbtwb_sim.wheel_parameters import WheelParameters


def test_steer_is_a_registered_model_kind():
    assert "steer" in MODEL_KIND_NAMES
    kind = registry.model_kind("steer")
    assert kind.name == "steer"
    assert isinstance(kind, ModelKind)


def test_the_bicycle_keeps_table_one_mass_distribution():
    """Mass, centre of mass and roll inertia about the contact line are Table I's (the fork's
    mass is taken out of the frame): m1 + m2, (m1 h1 + m2 h2) / (m1 + m2), I1 + m1 h1^2 + I2 +
    m2 h2^2 (the flywheel's own moment about its axle counts, its hinge is a separate dof)."""
    p = BikeParameters()
    model = load_steerable_model()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    frame = SteerableIndex(model).frame
    assert model.body_subtreemass[frame] == pytest.approx(p.m1 + p.m2, rel=1e-12)
    com = data.subtree_com[frame]
    assert com[2] == pytest.approx((p.m1 * p.h1 + p.m2 * p.h2) / (p.m1 + p.m2), abs=1e-12)
    assert com[0] == pytest.approx(0.0, abs=1e-12)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    roll = p.I1 + p.m1 * p.h1**2 + p.I2 + p.m2 * p.h2**2
    assert full[3, 3] == pytest.approx(roll, rel=1e-9)


def test_steering_starts_straight_and_the_servo_holds_it():
    cfg = replace(wheels_config(), model="steer", duration_s=0.5, settle_hold_s=0.1)
    kind = registry.model_kind("steer")
    model, indices = kind.build([BikeParameters()], [None], [cfg])
    data = mujoco.MjData(model)
    kind.start(model, data, indices, [cfg])
    ix = indices[0]
    assert data.qpos[ix.steer_qpos] == 0.0
    assert data.ctrl[ix.steer_servo] == 0.0
    assert model.actuator_forcerange[ix.steer_servo, 1] == SteerGeometry().servo_torque_limit_n_m


def test_a_stiff_steering_servo_gives_the_wheels_kind(monkeypatch):
    """Steering held rigidly, the steer kind is the wheels kind (locked steering): the 1 deg
    test's tilt histories agree."""
    stiff = SteerGeometry(
        servo_kp_n_m_rad=1000.0, servo_kv_n_m_s_rad=2.0, servo_torque_limit_n_m=100.0
    )
    monkeypatch.setitem(registry.MODEL_KINDS, "steer", SteerModel(stiff))
    base = replace(wheels_config(), duration_s=1.5, settle_hold_s=0.2)
    ctrl = controllers.load("paper_dpp4")
    wheels = simulate(replace(base, model="wheels"), ctrl, name="paper_dpp4")
    steer = simulate(replace(base, model="steer"), ctrl, name="paper_dpp4")
    assert steer.outcome == wheels.outcome
    nrms = normalized_rms_error(np.asarray(steer.tilt_rad), np.asarray(wheels.tilt_rad))
    assert nrms < 0.005


def test_a_batch_equals_single_runs():
    base = replace(wheels_config(), model="steer", duration_s=0.6, settle_hold_s=0.2)
    configs = [
        base,
        replace(base, theta0_deg=-0.5),
        replace(base, theta0_deg=0.2, wheels=WheelParameters(forward_speed_m_s=1.0)),
    ]
    ctrl = controllers.load("paper_dpp4")
    together = simulate_batch(configs, ctrl, name="paper_dpp4")
    for cfg, run in zip(configs, together, strict=True):
        alone = simulate(cfg, ctrl, name="paper_dpp4")
        assert run.outcome == alone.outcome
        np.testing.assert_allclose(run.tilt_rad, alone.tilt_rad, rtol=0.0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["ride_straight_1ms", "ride_straight_3ms", "ride_straight_5ms", "ride_push_3ms"]
)
def test_the_riding_scenarios_balance(name):
    from sbtwb_sim.sim.scenario import load_scenario

    scenario = load_scenario(name)
    assert all(v.config.loop.model == "steer" for v in scenario.variants)
    for controller in scenario.controllers:
        ctrl = controllers.load(controller)
        for variant in scenario.variants:
            assert simulate(variant.config, ctrl, name=controller).outcome == "balanced"


@pytest.mark.slow
def test_campaign_command_on_a_steer_scenario(tmp_path, capsys):
    """A campaign whose base scenario is a steer scenario runs through the campaign command."""
    import json

    import pyarrow.parquet as pq

    from sbtwb_sim.cli import main
    from sbtwb_sim.paths import scenarios_dir

    path = tmp_path / "steer.toml"
    path.write_text(
        f"""[campaign]
name = "steer_try"
scenario = "{scenarios_dir() / "ride_push_3ms.toml"}"
controllers = ["paper_dpp4"]
samples = 2
sampler = "random"
seed = 1
batch_size = 2

[distributions]
"bike.m1" = {{ dist = "uniform", low = 9.0, high = 11.0 }}
"simulation.duration_s" = {{ dist = "choice", values = [1.5] }}
"simulation.settle_hold_s" = {{ dist = "choice", values = [0.2] }}
""",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--workers", "1", "--json"]) == 0
    json.loads(capsys.readouterr().out)
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(rows) == 2 and {r["outcome"] for r in rows} <= {"balanced", "upright"}
    assert rows[0]["bike.m1"] != rows[1]["bike.m1"]


def test_a_steering_command_turns_the_bicycle():
    """The steering servo's target, written where a loop would write it, steers the front
    wheel: rolling at 2 m/s, the flywheel unpowered, a 5 deg target (steer > 0 is to the left)
    is reached within 0.1 s, the frame turns towards +y, and the turn throws the upright
    bicycle outwards (theta < 0: nothing leaned it into the turn first)."""
    from sbtwb_sim.physics.steer_kind import steer_addresses

    cfg = replace(wheels_config(), model="steer", theta0_deg=0.0)
    cfg = replace(cfg, wheels=WheelParameters(forward_speed_m_s=2.0))
    kind = registry.model_kind("steer")
    model, indices = kind.build([BikeParameters()], [None], [cfg])
    data = mujoco.MjData(model)
    kind.start(model, data, indices, [cfg])
    steer_qpos, _, servo, _ = steer_addresses(indices)
    data.ctrl[servo] = np.radians(5.0)
    mujoco.mj_step(model, data, round(0.1 / model.opt.timestep))
    assert data.qpos[steer_qpos[0]] == pytest.approx(np.radians(5.0), rel=0.2)
    ix = indices[0]
    assert data.qvel[ix.root_dof + 5] > 0.0  # yaw rate about +z: a left turn
    theta, _ = kind.reader(indices)(data.qpos, data.qvel)
    assert theta[0] < 0.0


def test_capture_model_steer_runs_the_steer_kind():
    """``sbtwb capture --model steer`` searches on the steer kind (its runs have the fork)."""
    from sbtwb_sim.commands.capture import _model_simulate

    run = _model_simulate(WheelParameters(), "steer")
    cfg = replace(wheels_config(), duration_s=0.2, settle_hold_s=0.1)
    result = run(cfg, controllers.load("paper_dpp4"), name="paper_dpp4")
    assert "fork" in result.body_names


def test_validate_refuses_model_steer(capsys):
    """``sbtwb validate`` compares the wheels kind with the hinge; it has no steer comparison
    (``validate-model --model steer`` has)."""
    from sbtwb_sim.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["validate", "--model", "steer", "--out", "unused"])
    assert exc.value.code == 2
