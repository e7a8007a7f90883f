"""The bicycle on its wheels: the generator, its mass bookkeeping, the tilt read-out, the
linearisation and the named effects that explain its differences from eq. (5)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError
from sbtwb_sim.physics.hinge import MODEL_PATH, mjcf_xml
from sbtwb_sim.physics.parts import GEOMETRY
from sbtwb_sim.physics.tyres import spheroid_crown_radius
from sbtwb_sim.physics.wheels import WheelsModel
from sbtwb_sim.physics.wheels_build import (
    WHEELS_MODEL_PATH,
    WheelsIndex,
    load_wheels_model,
    load_wheels_model_file,
    wheels_mjcf_xml,
)
from sbtwb_sim.physics.wheels_pose import place_upright, roll_state, roll_states
from sbtwb_sim.plant import BikeParameters, plant_matrices
from sbtwb_sim.sim.config import SimConfig
from sbtwb_sim.validation.wheels_linear import linearize_wheels, rest_sink_m
from sbtwb_sim.wheel_parameters import WheelParameters

OTHER = BikeParameters(
    I1=0.2, h1=0.2, I2=0.05, h2=0.3, m1=12.0, m2=5.0, Ke=0.05, Km=0.05, R=0.5, a=2.5, g=9.7
)


# Table I and the default wheels worked by hand (kg, m, kg m^2): the whole bicycle weighs
# m1 + m2 = 10.024 + 3.976; about the floor's contact line it has the hinge model's inertia
# I1 + m1 h1^2 + I2 + m2 h2^2 = 0.1404 + 0.22554 + 0.03289 + 0.1670914 (the wheels are part of m1
# and I1); the frame body is m1 less two wheels of 1 kg, and each wheel spins with 0.028.
TABLE1_MASS_KG = 14.0
TABLE1_ROLL_INERTIA_KG_M2 = 0.1404 + 0.22554 + 0.03289 + 0.1670914
TABLE1_FRAME_BODY_KG = 8.024
WHEEL_SPIN_KG_M2 = 0.028


def _carries_table_one(model: mujoco.MjModel) -> None:
    """The wheels model of Table I and the default wheels, against the numbers worked by hand."""
    idx = WheelsIndex(model)
    assert model.body_mass.sum() == pytest.approx(TABLE1_MASS_KG, rel=1e-15)
    assert model.body_mass[idx.frame] == pytest.approx(TABLE1_FRAME_BODY_KG, rel=1e-15)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # upright at the origin: the roll dof turns about the floor
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    roll = idx.root_dof + 3
    assert full[roll, roll] == pytest.approx(TABLE1_ROLL_INERTIA_KG_M2, rel=1e-13)
    assert full[idx.rear_dof, idx.rear_dof] == pytest.approx(WHEEL_SPIN_KG_M2, rel=1e-15)
    assert full[idx.front_dof, idx.front_dof] == pytest.approx(WHEEL_SPIN_KG_M2, rel=1e-15)


def test_committed_wheels_model_carries_table_one_worked_by_hand() -> None:
    """The committed file itself, not its generator."""
    _carries_table_one(mujoco.MjModel.from_xml_path(str(WHEELS_MODEL_PATH)))


def test_committed_wheels_model_is_generated_from_the_parameters() -> None:
    assert WHEELS_MODEL_PATH.read_text(encoding="utf-8") == wheels_mjcf_xml(), (
        "models/sbtwb_wheels.xml is stale: sbtwb validate-model --model wheels --write-model"
    )
    # ...and the hinge model is untouched by the shared pieces
    assert MODEL_PATH.read_text(encoding="utf-8") == mjcf_xml()
    load_wheels_model_file()  # compiles


def test_wheel_defaults_are_the_hinge_drawing() -> None:
    w = WheelParameters()
    assert w.wheel_radius_m == GEOMETRY["wheel_radius_m"]
    assert w.wheelbase_m == pytest.approx(GEOMETRY["length_m"] - 2 * GEOMETRY["wheel_radius_m"])


@pytest.mark.parametrize("params", [BikeParameters(), OTHER], ids=["table1", "other"])
def test_frame_and_wheels_carry_table_one(params: BikeParameters) -> None:
    """Frame + wheels: mass m1, centre of mass at h1, roll inertia I1 about it (parallel axes)."""
    m = load_wheels_model(params)
    idx = WheelsIndex(m)
    bodies = [idx.frame, idx.rear_wheel, idx.front_wheel]
    mass = sum(m.body_mass[b] for b in bodies)
    assert mass == pytest.approx(params.m1, rel=1e-14)
    heights = [
        m.body_ipos[idx.frame, 2],
        m.body_pos[idx.rear_wheel, 2],
        m.body_pos[idx.front_wheel, 2],
    ]
    com = sum(m.body_mass[b] * z for b, z in zip(bodies, heights, strict=True)) / mass
    assert com == pytest.approx(params.h1, rel=1e-12)
    roll = sum(
        m.body_inertia[b][0] + m.body_mass[b] * (z - params.h1) ** 2
        for b, z in zip(bodies, heights, strict=True)
    )
    assert roll == pytest.approx(params.I1, rel=1e-12)
    assert m.body_mass[idx.flywheel] == params.m2
    assert m.body_inertia[idx.flywheel][0] == params.I2
    np.testing.assert_array_equal(m.body_pos[idx.flywheel], [0.0, 0.0, params.h2])
    assert m.body_mass.sum() == pytest.approx(params.m1 + params.m2, rel=1e-14)


def test_too_heavy_wheels_are_refused() -> None:
    with pytest.raises(InputError, match=r"wheels\.wheel_mass_kg"):
        wheels_mjcf_xml(wheels=WheelParameters(wheel_mass_kg=6.0))
    with pytest.raises(InputError, match="crown_radius_m"):
        WheelParameters(crown_radius_m=0.3)
    with pytest.raises(InputError, match="friction"):
        WheelParameters(friction=-1.0)
    with pytest.raises(InputError, match="contact_impedance"):
        WheelParameters(contact_impedance=1.0)


def test_spheroid_crown_radius() -> None:
    """At the tread the spheroid's meridian has the crown radius; off it, an ellipse's curvature."""
    w = WheelParameters()
    assert spheroid_crown_radius(w, 0.0) == pytest.approx(w.crown_radius_m, rel=1e-12)
    # independent: curvature radius of x = r cos t, y = b sin t by finite differences of the
    # parametrisation, at the point whose normal leans by 15 deg
    r, b = w.wheel_radius_m, math.sqrt(w.crown_radius_m * w.wheel_radius_m)
    lean = math.radians(15)
    t = math.atan(b / r * math.tan(lean))
    dx, dy = -r * math.sin(t), b * math.cos(t)
    ddx, ddy = -r * math.cos(t), -b * math.sin(t)
    radius = (dx**2 + dy**2) ** 1.5 / abs(dx * ddy - dy * ddx)
    assert spheroid_crown_radius(w, lean) == pytest.approx(radius, rel=1e-12)


@pytest.mark.parametrize("theta_deg", [-10.0, 0.0, 1.0, 20.0])
def test_place_upright_reads_back_the_tilt(theta_deg: float) -> None:
    m = load_wheels_model()
    idx = WheelsIndex(m)
    d = mujoco.MjData(m)
    sink = place_upright(m, d, math.radians(theta_deg), index=idx)
    th, thd, phd = roll_state(d, idx)
    assert th == pytest.approx(math.radians(theta_deg), abs=1e-14)
    assert thd == 0.0 and phd == 0.0
    # both tyres touch the floor, sunk by the rest penetration, the contacts at y = 0
    assert d.ncon == 2
    for i in range(2):
        assert d.contact[i].dist == pytest.approx(-sink, rel=1e-3)
        assert abs(d.contact[i].pos[1]) < 1e-9
    # theta > 0 leans towards +y: the frame's up axis has a +y component sin(theta)
    up = d.xmat[idx.frame].reshape(3, 3)[:, 2]
    assert up[1] == pytest.approx(math.sin(math.radians(theta_deg)), abs=1e-14)


def test_roll_rate_is_the_derivative_of_the_tilt() -> None:
    """theta_dot from the angular velocity equals d theta / dt of the quaternion read-out."""
    m = load_wheels_model()
    idx = WheelsIndex(m)
    d = mujoco.MjData(m)
    place_upright(m, d, math.radians(3.0), index=idx)
    d.qvel[idx.root_dof + 3 : idx.root_dof + 6] = (-0.4, 0.3, 0.7)  # roll, pitch and yaw rates
    h = 1e-7
    q0 = d.qpos.copy()
    q1 = d.qpos.copy()
    mujoco.mj_integratePos(m, q1, d.qvel, h)
    th0, thd, _ = roll_states(q0, d.qvel, idx)
    th1, _, _ = roll_states(q1, d.qvel, idx)
    assert thd == pytest.approx((th1 - th0) / h, rel=1e-5)


def test_rest_sink_follows_mujoco_documented_formula() -> None:
    """The settled penetration is MuJoCo's ``g (1 - d) timeconst^2`` to within 20 % (the formula
    is for one contact with an exact regulariser; two tyres share the load here)."""
    for w in (WheelParameters(), WheelParameters(contact_impedance=0.9)):
        m = load_wheels_model(wheels=w)
        d = mujoco.MjData(m)
        sink = place_upright(m, d, 0.0)
        assert sink == pytest.approx(rest_sink_m(BikeParameters(), w), rel=0.2)


def test_falls_like_the_rolling_pendulum_at_first() -> None:
    """Released at 1 deg with the motor off, the initial roll acceleration is the closed form
    ``(B_ - M rho) g sin(theta) / J`` (the wheels roll on their crown about the contact point)."""
    p = BikeParameters()
    for rho in (0.001, 0.02):
        w = WheelParameters(crown_radius_m=rho)
        m = load_wheels_model(p, w)
        idx = WheelsIndex(m)
        d = mujoco.MjData(m)
        theta = math.radians(1.0)
        place_upright(m, d, theta, index=idx)
        d.ctrl[:] = 0.0
        # the flywheel is free (no torque at rest): the frame equation is (A_ - I2) theta_ddot
        dt = 1e-4
        m.opt.timestep = dt
        for _ in range(10):
            mujoco.mj_step(m, d)
        _, thd, _ = roll_state(d, idx)
        j = p.total_inertia - p.I2
        expected = (p.gravity_moment - (p.m1 + p.m2) * rho) * p.g * math.sin(theta) / j
        assert thd / (10 * dt) == pytest.approx(expected, rel=0.01)


def test_linearization_matches_eq5_with_the_crown_effect() -> None:
    """MuJoCo's reduced linearisation: eq. (5) with the gravity entries times (B_ - M rho)/B_,
    to 1e-4 of each entry; the other differences are below 1e-4 of the matrix scale."""
    p = BikeParameters()
    for w in (WheelParameters(), WheelParameters(crown_radius_m=0.01)):
        lin = linearize_wheels(load_wheels_model(p, w, supply_v=None))
        A5, B5, _, _ = plant_matrices(p)
        factor = (p.gravity_moment - (p.m1 + p.m2) * w.crown_radius_m) / p.gravity_moment
        expected = A5.copy()
        expected[1:, 0] *= factor
        np.testing.assert_allclose(lin.A[1:, 0], expected[1:, 0], rtol=1e-4)
        scale = np.max(np.abs(A5))
        assert np.max(np.abs(lin.A - expected)) < 1e-4 * scale
        assert np.max(np.abs(lin.B - B5)) < 1e-4 * np.max(np.abs(B5))
        assert lin.decoupling < 1e-6 * scale


def test_validate_model_wheels_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate-model", "--model", "wheels", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is True and out["model_file_current"] is True
    assert len(out["entries"]) == 12
    assert all(e["ok"] for e in out["entries"])
    gravity = next(e for e in out["entries"] if (e["row"], e["col"]) == ("theta_dot", "theta"))
    assert gravity["effects"]["crown radius"] == pytest.approx(gravity["difference"], rel=1e-3)
    assert main(["validate-model", "--model", "wheels"]) == 0
    text = capsys.readouterr().out
    assert "PASS" in text and "crown" in text


def test_a_wrong_effect_is_not_explained() -> None:
    """The check can fail: a model whose crown is not the one the prediction assumes."""
    from sbtwb_sim.validation import wheels_linear

    p = BikeParameters()
    w = WheelParameters()
    lin = linearize_wheels(load_wheels_model(p, replace(w, crown_radius_m=0.015), supply_v=None))
    Ap, _ = wheels_linear.predicted_roll_matrices(p, w, sink_m=None)
    rest = abs(lin.A[1, 0] - Ap[1, 0])
    diff = abs(lin.A[1, 0] - plant_matrices(p)[0][1, 0])
    assert rest > wheels_linear.EXPLAIN_REL * diff


def test_a_batch_of_bicycles_on_wheels_moves_as_each_alone() -> None:
    """WheelsModel.build: three bicycles in one model (different tilts, crowns and masses) fall
    with the motor off exactly as each does in its own model (they never touch each other)."""
    kind = WheelsModel()
    params = [BikeParameters(), replace(OTHER, g=9.81), BikeParameters(m2=5.0)]  # one gravity
    wheels = [WheelParameters(), WheelParameters(crown_radius_m=0.01), WheelParameters()]
    thetas = [math.radians(1.0), math.radians(-2.0), math.radians(0.5)]
    configs = [
        SimConfig(model="wheels", wheels=w, theta0_deg=math.degrees(t))
        for w, t in zip(wheels, thetas, strict=True)
    ]
    model, indices = kind.build(params, [15.0, 15.0, None], configs)
    data = mujoco.MjData(model)
    kind.start(model, data, indices, configs)
    th0, _, _ = kind.read_states(data.qpos, data.qvel, indices)
    np.testing.assert_allclose(th0, thetas, atol=1e-14)
    for _ in range(200):  # 0.1 s
        mujoco.mj_step(model, data)
    together, _, _ = kind.read_states(data.qpos, data.qvel, indices)
    for i, (p, w, theta) in enumerate(zip(params, wheels, thetas, strict=True)):
        alone = kind.single(p, 15.0, w)
        d = mujoco.MjData(alone)
        place_upright(alone, d, theta)
        for _ in range(200):
            mujoco.mj_step(alone, d)
        th, _, _ = roll_state(d, WheelsIndex(alone))
        assert together[i] == pytest.approx(th, abs=1e-7), i
    assert model.actuator_ctrllimited[indices[2].motor] == 0  # supply None: unlimited


def test_write_model_wheels(tmp_path, monkeypatch, capsys: pytest.CaptureFixture[str]) -> None:
    """`validate-model --model wheels --write-model` writes the generator's text."""
    from sbtwb_sim.physics import wheels_build as wheels_module

    target = tmp_path / "sbtwb_wheels.xml"
    monkeypatch.setattr(wheels_module, "WHEELS_MODEL_PATH", target)
    main(["validate-model", "--model", "wheels", "--write-model", "--json"])
    assert target.read_text(encoding="utf-8") == wheels_mjcf_xml()
    _carries_table_one(load_wheels_model_file(target))  # what was written is the bicycle
