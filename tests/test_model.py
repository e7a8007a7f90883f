"""The MuJoCo model: one source of truth with the parameters, the dcmotor, the linearisation."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from sbtwb_sim.cli import main
from sbtwb_sim.physics.drive import motor_constant
from sbtwb_sim.physics.hinge import (
    MODEL_PATH,
    HingeModel,
    ModelIndex,
    linearize,
    load_model,
    load_model_file,
    mjcf_xml,
)
from sbtwb_sim.physics.kind import MODEL_KIND_NAMES, ModelKind
from sbtwb_sim.physics.loads import frame_inertial, frame_inertials
from sbtwb_sim.physics.parts import GEOMETRY
from sbtwb_sim.physics.registry import MODEL_KINDS, model_kind
from sbtwb_sim.plant import BikeParameters, plant_matrices

OTHER = BikeParameters(
    I1=0.2, h1=0.2, I2=0.05, h2=0.3, m1=12.0, m2=5.0, Ke=0.05, Km=0.03, R=0.5, a=2.5, g=9.7
)


def test_committed_model_is_generated_from_the_parameters() -> None:
    assert MODEL_PATH.read_text(encoding="utf-8") == mjcf_xml(), (
        "models/sbtwb.xml is stale: regenerate it with `sbtwb validate-model --write-model`"
    )


# Table I worked by hand (kg, m, kg m^2): m1 = 10.024, m2 = 3.976, h1 = 0.15, h2 = 0.205,
# I1 = 0.1404, I2 = 0.03289. The frame about the contact line: I1 + m1 h1^2 = 0.1404 + 0.22554;
# the flywheel's mass about it: m2 h2^2 = 3.976 * 0.042025 = 0.1670914.
TABLE1_MASS_KG = 14.0
TABLE1_FRAME_ABOUT_CONTACT_KG_M2 = 0.36594
TABLE1_FLYWHEEL_AXLE_KG_M2 = 0.03289
TABLE1_TILT_INERTIA_KG_M2 = 0.36594 + 0.03289 + 0.1670914  # everything about the contact line


def _mass_matrix(model: mujoco.MjModel) -> np.ndarray:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full


def test_committed_model_carries_table_one_worked_by_hand() -> None:
    """The committed file itself, against Table I by hand: not against its generator."""
    m = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    idx = ModelIndex(m)
    assert m.body_mass.sum() == pytest.approx(TABLE1_MASS_KG, rel=1e-15)
    frame_about_contact = m.body_inertia[idx.frame][0] + m.body_mass[idx.frame] * (
        m.body_ipos[idx.frame][2] ** 2
    )
    assert frame_about_contact == pytest.approx(TABLE1_FRAME_ABOUT_CONTACT_KG_M2, rel=1e-14)
    M = _mass_matrix(m)  # MuJoCo's own mass matrix of (theta, phi), upright
    assert M[idx.tilt_dof, idx.tilt_dof] == pytest.approx(TABLE1_TILT_INERTIA_KG_M2, rel=1e-14)
    assert M[idx.wheel_dof, idx.wheel_dof] == pytest.approx(TABLE1_FLYWHEEL_AXLE_KG_M2, rel=1e-14)
    assert M[idx.tilt_dof, idx.wheel_dof] == pytest.approx(TABLE1_FLYWHEEL_AXLE_KG_M2, rel=1e-14)
    # eq. (5) by hand: A[theta_dot, theta] = (m1 h1 + m2 h2) g / (I1 + m1 h1^2 + m2 h2^2)
    # = (1.5036 + 0.81508) 9.81 / (0.36594 + 0.1670914)
    A, B = linearize(m)
    assert A[1, 0] == pytest.approx((1.5036 + 0.81508) * 9.81 / 0.5330314, rel=1e-6)
    # B: the motor's stall torque per volt a K / R = 0.04215 / 0.267 on the flywheel, against the
    # frame: B[theta_dot] = -(a K / R) / (I1 + m1 h1^2 + m2 h2^2)
    assert B[1, 0] == pytest.approx(-0.04215 / 0.267 / 0.5330314, rel=1e-6)


def test_every_kind_name_has_its_kind() -> None:
    """The kind names are defined once; the registry holds one kind per name, in order."""
    assert tuple(MODEL_KINDS) == MODEL_KIND_NAMES
    for name in MODEL_KIND_NAMES:
        kind = model_kind(name)
        assert kind.name == name
        assert isinstance(kind, ModelKind)  # every method of the protocol
    with pytest.raises(KeyError):
        model_kind("rails")


def test_batch_of_hinged_bicycles_is_each_alone() -> None:
    """A batch of different bicycles: each one's masses and motor are its own parameters', and
    with the same start each moves exactly as in a batch of one (the first one's gravity holds
    for all)."""
    params = [BikeParameters(), replace(OTHER, g=9.81), BikeParameters(m2=5.0)]
    supplies = [15.0, None, 12.0]
    kind = HingeModel()
    model, indices = kind.build(params, supplies)
    for p, ix in zip(params, indices, strict=True):
        assert model.body_mass[ix.frame] == p.m1 and model.body_mass[ix.flywheel] == p.m2
        assert model.actuator_gear[ix.motor][0] == p.a
    assert not model.actuator_ctrllimited[indices[1].motor]
    np.testing.assert_array_equal(model.actuator_ctrlrange[indices[2].motor], [-12.0, 12.0])
    data = mujoco.MjData(model)
    for ix in indices:
        data.qpos[ix.tilt_qpos] = 0.01
    for _ in range(100):
        mujoco.mj_step(model, data)
    for i, (p, supply) in enumerate(zip(params, supplies, strict=True)):
        alone, (ix,) = kind.build([p], [supply])
        d = mujoco.MjData(alone)
        d.qpos[ix.tilt_qpos] = 0.01
        for _ in range(100):
            mujoco.mj_step(alone, d)
        assert data.qpos[indices[i].tilt_qpos] == d.qpos[ix.tilt_qpos]


@pytest.mark.parametrize("params", [BikeParameters(), OTHER], ids=["table1", "other"])
def test_compiled_model_equals_the_parameters(params: BikeParameters) -> None:
    m = load_model(params)
    idx = ModelIndex(m)
    # frame: m1 at h1 on the upright axis, I1 about the tilt axis through its centre of mass
    assert m.body_mass[idx.frame] == params.m1
    np.testing.assert_array_equal(m.body_ipos[idx.frame], [0.0, 0.0, params.h1])
    assert m.body_inertia[idx.frame][0] == params.I1
    np.testing.assert_array_equal(m.body_iquat[idx.frame], [1, 0, 0, 0])
    # flywheel: m2 on its axis at h2, I2 about it
    assert m.body_mass[idx.flywheel] == params.m2
    np.testing.assert_array_equal(m.body_pos[idx.flywheel], [0.0, 0.0, params.h2])
    np.testing.assert_array_equal(m.body_ipos[idx.flywheel], [0.0, 0.0, 0.0])
    assert m.body_inertia[idx.flywheel][0] == params.I2
    # the payload starts massless
    assert m.body_mass[idx.payload] == 0.0
    assert m.body_mass.sum() == pytest.approx(params.m1 + params.m2, rel=0, abs=0)
    # both hinges along -x, through the contact line and the flywheel's centre
    np.testing.assert_array_equal(m.jnt_axis[m.joint("tilt").id], [-1, 0, 0])
    np.testing.assert_array_equal(m.jnt_axis[m.joint("flywheel").id], [-1, 0, 0])
    np.testing.assert_array_equal(m.jnt_pos, np.zeros((2, 3)))
    # dcmotor: resistance and K = sqrt(Km Ke) as MuJoCo stores them, gear a, +-15 V
    assert m.actuator_gainprm[idx.motor][0] == pytest.approx(params.R, rel=1e-15)
    assert m.actuator_gainprm[idx.motor][1] == pytest.approx(motor_constant(params), rel=1e-15)
    assert m.actuator_gear[idx.motor][0] == params.a
    assert m.actuator_dyntype[idx.motor] == mujoco.mjtDyn.mjDYN_DCMOTOR
    assert m.na == 0  # no inductance, no thermal model: no actuator state
    assert bool(m.actuator_ctrllimited[idx.motor])
    np.testing.assert_array_equal(m.actuator_ctrlrange[idx.motor], [-15.0, 15.0])
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -params.g])
    assert m.opt.timestep == 0.0005
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_geoms_are_visual_only_and_massless() -> None:
    m = load_model()
    assert m.ngeom >= 15
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    # Doubling every geom's size must not change any mass or inertia (explicit inertials only).
    xml = mjcf_xml().replace('<geom contype="0"', '<geom contype="0" density="5000"')
    m2 = mujoco.MjModel.from_xml_string(xml)
    np.testing.assert_array_equal(m.body_mass, m2.body_mass)
    np.testing.assert_array_equal(m.body_inertia, m2.body_inertia)
    names = {m.geom(i).name for i in range(m.ngeom)}
    for needed in ("rear_wheel", "front_wheel", "flywheel_disc", "flywheel_mark", "motor_body"):
        assert needed in names


def test_visual_size_is_the_papers_bicycle() -> None:
    m = load_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # bounding extent of the wheels along x and of the handlebar along y
    rear, front = d.geom("rear_wheel").xpos, d.geom("front_wheel").xpos
    r = m.geom("rear_wheel").size[0]
    assert front[0] - rear[0] + 2 * r == pytest.approx(GEOMETRY["length_m"])
    assert rear[2] - r == pytest.approx(0.0)  # the wheels touch the ground (contact line)
    fly = m.geom("flywheel_disc").size[0]
    assert 2 * fly == pytest.approx(GEOMETRY["flywheel_diameter_m"])
    bar = m.geom("handlebar")  # a capsule across the bicycle: half-length = half the width
    assert 2 * bar.size[1] == pytest.approx(GEOMETRY["width_m"])
    assert d.geom("handlebar").xpos[2] + bar.size[0] == pytest.approx(GEOMETRY["height_m"])


def test_positive_tilt_leans_towards_plus_y() -> None:
    m = load_model()
    d = mujoco.MjData(m)
    d.qpos[ModelIndex(m).tilt_qpos] = 0.1
    mujoco.mj_forward(m, d)
    com = d.body("frame").xipos
    assert com[1] == pytest.approx(m.body_ipos[1][2] * math.sin(0.1))
    assert com[2] == pytest.approx(m.body_ipos[1][2] * math.cos(0.1))


def test_supply_limit_can_be_lifted() -> None:
    assert not load_model(supply_v=None).actuator_ctrllimited[0]
    np.testing.assert_array_equal(load_model(supply_v=12.0).actuator_ctrlrange[0], [-12, 12])
    with pytest.raises(ValueError):
        load_model(supply_v=-1.0)
    m = load_model_file(supply_v=None)
    assert not m.actuator_ctrllimited[0]


def test_dcmotor_current_law() -> None:
    """Actuator force = K i with i = (U - a K phi_dot) / R, torque on the flywheel a K i."""
    p = OTHER
    m = load_model(p, supply_v=None)
    d = mujoco.MjData(m)
    idx = ModelIndex(m)
    d.ctrl[idx.motor] = 7.0
    d.qvel[idx.wheel_dof] = 30.0
    d.qvel[idx.tilt_dof] = -2.0
    mujoco.mj_forward(m, d)
    K = motor_constant(p)
    i = (7.0 - p.a * K * 30.0) / p.R
    assert d.actuator_force[idx.motor] == pytest.approx(K * i, rel=1e-12)
    assert d.qfrc_actuator[idx.wheel_dof] == pytest.approx(p.a * K * i, rel=1e-12)
    assert d.qfrc_actuator[idx.tilt_dof] == 0.0


def _check_linearisation(params: BikeParameters, model: mujoco.MjModel) -> float:
    A, B = linearize(model)
    A5, B5, _, _ = plant_matrices(params)
    worst = 0.0
    for mj, ref in ((A, A5), (B, B5)):
        scale = np.max(np.abs(ref))
        zero = ref == 0.0
        assert np.all(np.abs(mj[zero]) < 1e-9 * scale)
        rel = np.abs(mj[~zero] - ref[~zero]) / np.abs(ref[~zero])
        worst = max(worst, float(rel.max()))
    return worst


def test_linearisation_matches_eq5() -> None:
    assert _check_linearisation(BikeParameters(), load_model_file(supply_v=None)) < 1e-6


def test_linearisation_matches_eq5_for_other_parameters_with_equal_constants() -> None:
    p = BikeParameters(I1=0.2, h1=0.2, I2=0.05, h2=0.3, m1=12, m2=5, Ke=0.05, Km=0.05, R=0.5, a=2.5)
    assert _check_linearisation(p, load_model(p)) < 1e-6


def test_unequal_motor_constants_use_the_geometric_mean() -> None:
    """MuJoCo's K = sqrt(Km Ke): eq. (5) with Km = Ke = K is what it simulates."""
    A, B = linearize(load_model(OTHER))
    K = motor_constant(OTHER)
    same = BikeParameters(**{**OTHER.to_dict(), "Km": K, "Ke": K})
    A5, B5, _, _ = plant_matrices(same)
    np.testing.assert_allclose(A, A5, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(B, B5, rtol=1e-6, atol=1e-9)


def test_validate_model_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate-model", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is True
    assert out["max_rel_error"] < 0.01
    assert len(out["entries"]) == 12
    assert sum(e["zero"] for e in out["entries"]) == 5
    assert main(["validate-model"]) == 0
    text = capsys.readouterr().out
    assert "PASS" in text and "A[theta_dot, theta]" in text


def test_validate_model_with_unequal_constants_fails(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Km != Ke: MuJoCo's single constant cannot reproduce eq. (5), and the command says so."""
    path = tmp_path / "bike.toml"
    path.write_text("[bike]\nKm = 0.05\nKe = 0.03\n", encoding="utf-8")
    assert main(["validate-model", "--params", str(path)]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_validate_model_bad_params(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bike.toml"
    path.write_text("[bike]\nmass = 3\n", encoding="utf-8")
    assert main(["validate-model", "--params", str(path)]) == 2
    err = capsys.readouterr().err
    assert "mass" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("payload", "frame_quat"),
    [
        ((2.0, (0.0, 0.0, 0.4), (0.01, 0.02, 0.03)), "1 0 0 0"),
        ((1.5, (0.0, 0.05, 0.35), (0.004, 0.002, 0.003)), "1 0 0 0"),
        ((0.7, (0.1, -0.03, 0.2), (0.001, 0.002, 0.0015)), "0.9 0.1 -0.3 0.2"),
    ],
)
def test_frame_inertial_is_mujocos_own_fused_body(payload, frame_quat) -> None:
    """Independent source: MuJoCo's compiler, which fuses a static child body into its parent
    (``fusestatic``) by its own rigid-body sum; the tensors must agree."""
    mass, centre, inertia = payload
    xml = f"""<mujoco><compiler fusestatic="true" inertiafromgeom="false"/><worldbody>
      <body name="frame"><joint type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0.15" mass="10.024" diaginertia="0.1404 1.2531 1.1829"
                  quat="{frame_quat}"/>
        <body name="payload" pos="{centre[0]} {centre[1]} {centre[2]}">
          <inertial pos="0 0 0" mass="{mass}" diaginertia="{inertia[0]} {inertia[1]} {inertia[2]}"/>
        </body></body></worldbody></mujoco>"""
    fused = mujoco.MjModel.from_xml_string(xml)
    assert fused.nbody == 2  # the payload was fused into the frame
    alone = mujoco.MjModel.from_xml_string(xml.replace('mass="' + str(mass) + '"', 'mass="0"'))
    f = 1
    base = (
        float(alone.body_mass[f]), alone.body_ipos[f].copy(), alone.body_inertia[f].copy(),
        alone.body_iquat[f].copy(),
    )  # fmt: skip
    m, c, moments, q = frame_inertial(base, payload)

    def tensor(moments: np.ndarray, quat: np.ndarray) -> np.ndarray:
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
        R = R.reshape(3, 3)
        return (R * moments) @ R.T

    assert m == pytest.approx(fused.body_mass[f], rel=1e-14)
    np.testing.assert_allclose(c, fused.body_ipos[f], atol=1e-14)
    np.testing.assert_allclose(
        tensor(moments, q), tensor(fused.body_inertia[f], fused.body_iquat[f]), atol=1e-12
    )
    # no payload: the frame's own inertial, bit for bit
    same = frame_inertial(base, (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    assert same[0] == base[0] and all(
        np.array_equal(a, b) for a, b in zip(same[1:], base[1:], strict=True)
    )


def test_a_load_and_a_push_act_on_the_frame_body() -> None:
    """apply_load: the frame and the load as one body, a zero load restores the frame bit for bit;
    apply_force: the lateral force on the frame, released by zeros."""
    kind = model_kind("hinge")
    model, indices = kind.build([BikeParameters(), OTHER], [15.0, 15.0])
    frames = np.array([ix.frame for ix in indices])
    bases = frame_inertials(model, frames)
    kind.apply_load(model, int(frames[1]), bases[1], (2.0, (0.0, 0.0, 0.4), (0.01, 0.02, 0.03)))
    assert model.body_mass[frames[1]] == OTHER.m1 + 2.0
    assert model.body_ipos[frames[1]][2] == pytest.approx((OTHER.m1 * OTHER.h1 + 0.8) / 14.0)
    assert model.body_mass[frames[0]] == BikeParameters().m1  # the other bicycle untouched
    kind.apply_load(model, int(frames[1]), bases[1], (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    assert model.body_mass[frames[1]] == bases[1][0]
    np.testing.assert_array_equal(model.body_ipos[frames[1]], bases[1][1])
    data = mujoco.MjData(model)
    heights = model.body_ipos[frames, 2].copy()
    force, moment = np.array([3.0, -2.0]), np.zeros(2)
    kind.apply_force(data.xfrc_applied, frames, force, moment, heights, np.zeros(2))
    np.testing.assert_array_equal(data.xfrc_applied[frames, 1], force)
    np.testing.assert_array_equal(data.xfrc_applied[frames, 3], force * heights)
    kind.apply_force(data.xfrc_applied, frames, np.zeros(2), moment, heights, np.zeros(2))
    assert not data.xfrc_applied.any()
