"""The fixed-rate loop: agreement with the linear model, physics bookkeeping, outcomes, events."""

from __future__ import annotations

import dataclasses
import math

import control
import mujoco
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.analysis.response import initial_tilt_response
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import SimulationInterrupted, simulate
from sbtwb_sim.physics.drive import motor_constant
from sbtwb_sim.physics.hinge import ModelIndex, load_model
from sbtwb_sim.plant import BikeParameters, linear_plant
from sbtwb_sim.sim.config import LoadChange, Push, SensorConfig, SimConfig, Wind
from sbtwb_sim.task.result import OUTCOMES

PAPER = SimConfig(duration_s=5.0, theta0_deg=1.0, supply_v=None)  # Figs. 5, 6, 8, 9
ZERO = control.ss([], [], [], [[0.0]])  # no controller: U = 0 (the motor still brakes)

# Expected outcomes from theta0 = 1 deg, ideal sensor, 5 s (1 kHz, Tustin, 0.5 ms RK4). Unlimited
# supply: the three paper controllers bring the bike back to well inside 0.1 deg (the linear
# closed loop is stable, analysis.verdict; peak |U| about 178 V at t = 0: the controllers'
# feed-through, about -1.06e4 V/rad, acts at once); DPP3 is unstable in closed loop (the paper's
# own verdict) and falls. At 15 V without anti-windup the same controllers saturate at once,
# their unstable and integrating states wind up, and the bike falls within 0.8 s (their capture
# angle without anti-windup is 0.955 deg < 1 deg, issue 9). With conditioning (the default) they
# balance from 1 deg at 15 V (issue 9's measurement; 1 deg is far inside the 5.785 deg bound of
# any +-15 V input, and inside their measured 15 V capture angle with conditioning).
EXPECTED = {
    ("paper_r15", None, "conditioning"): "balanced",
    ("paper_dpp5", None, "conditioning"): "balanced",
    ("paper_dpp4", None, "conditioning"): "balanced",
    ("paper_dpp3", None, "conditioning"): "fell",
    ("paper_r15", 15.0, "none"): "fell",
    ("paper_dpp4", 15.0, "none"): "fell",
    ("paper_r15", 15.0, "conditioning"): "balanced",
    ("paper_dpp4", 15.0, "conditioning"): "balanced",
}


@pytest.fixture(scope="module")
def paper_runs() -> dict[str, object]:
    return {n: simulate(PAPER, controllers.load(n), name=n) for n in ("paper_r15", "paper_dpp4")}


@pytest.mark.parametrize("name", ["paper_r15", "paper_dpp5", "paper_dpp4"])
def test_initial_tilt_matches_the_linear_model(name: str) -> None:
    """Normalised RMS error (RMS difference / peak |theta|) over 5 s at most 1 %."""
    R = controllers.load(name)
    run = simulate(PAPER, R, name=name)
    lti = initial_tilt_response(linear_plant(), R, math.radians(1.0), 5.0, 1e-3)
    assert run.time_s.shape == lti.time_s.shape
    np.testing.assert_allclose(run.time_s, lti.time_s, atol=1e-12)
    nrms = np.sqrt(np.mean((run.tilt_rad - lti.tilt_rad) ** 2)) / np.max(np.abs(lti.tilt_rad))
    assert nrms <= 0.01
    assert run.outcome == "balanced"


@pytest.mark.parametrize(("name", "supply", "anti_windup"), list(EXPECTED))
def test_expected_outcomes(name: str, supply: float | None, anti_windup: str) -> None:
    config = dataclasses.replace(PAPER, supply_v=supply, anti_windup=anti_windup)
    run = simulate(config, controllers.load(name), name=name)
    assert run.outcome == EXPECTED[(name, supply, anti_windup)]
    if run.outcome == "fell":
        assert run.fall_time_s is not None and run.fall_time_s < PAPER.duration_s
        assert abs(run.tilt_rad[-1]) > math.radians(PAPER.fall_limit_deg)
        assert np.all(np.abs(run.tilt_rad[:-1]) <= math.radians(PAPER.fall_limit_deg))
        assert run.physics_steps == (run.time_s.size - 1) * 2  # none after the fall sample
    if supply is not None:
        assert run.max_abs_voltage_v <= supply
        assert run.saturated_fraction > (0.5 if run.outcome == "fell" else 0.0)


def test_result_fields_are_consistent(paper_runs) -> None:
    run = paper_runs["paper_dpp4"]
    n = run.time_s.size
    assert n == 5001 and run.physics_steps == 5000 * 2
    for arr in (
        run.tilt_rad, run.tilt_rate_rad_s, run.tilt_measured_rad, run.wheel_speed_rad_s,
        run.wheel_speed_measured_rad_s, run.voltage_cmd_v, run.voltage_applied_v, run.current_a,
        run.disturbance_force_n, run.disturbance_torque_nm,
    ):  # fmt: skip
        assert arr.shape == (n,) and np.all(np.isfinite(arr))
    np.testing.assert_array_equal(run.tilt_measured_rad, run.tilt_rad)
    np.testing.assert_array_equal(run.voltage_applied_v, run.voltage_cmd_v)
    assert run.body_names == ["frame", "flywheel", "payload"]
    assert run.body_pos_m.shape == (n, 3, 3) and run.body_quat_wxyz.shape == (n, 3, 4)
    np.testing.assert_allclose(np.linalg.norm(run.body_quat_wxyz, axis=2), 1.0, atol=1e-12)
    # the frame turns about -x by theta: q = (cos theta/2, -sin theta/2, 0, 0)
    half = run.tilt_rad / 2
    expected = np.stack([np.cos(half), -np.sin(half), 0 * half, 0 * half], axis=1)
    np.testing.assert_allclose(run.body_quat_wxyz[:, 0], expected, atol=1e-9)
    # the flywheel's centre rides on the frame at h2
    h2 = BikeParameters().h2
    np.testing.assert_allclose(run.body_pos_m[:, 1, 1], h2 * np.sin(run.tilt_rad), atol=1e-9)
    assert run.max_abs_tilt_deg == pytest.approx(1.0)
    assert run.max_abs_voltage_v == pytest.approx(np.max(np.abs(run.voltage_applied_v)))
    assert run.final_wheel_speed_rad_s == run.wheel_speed_rad_s[-1]
    assert run.controller_order == 4 and run.seed == 0 and run.wall_s > 0
    assert run.outcome in OUTCOMES
    kinds = [e.kind for e in run.events]
    assert kinds[-1] == "outcome" and "settled" in kinds
    # the one settling criterion: the first time after which it stays in settle_band_deg (0.1)
    after = run.time_s >= run.settling_time_s
    band = np.radians(PAPER.settle_band_deg)
    assert np.all(np.abs(run.tilt_rad[after]) <= band)
    assert np.abs(run.tilt_rad[~after][-1]) > band
    (settled,) = [e for e in run.events if e.kind == "settled"]
    assert settled.time_s == run.settling_time_s


def test_current_is_mujocos_dcmotor_current(paper_runs) -> None:
    """The recorded current equals MuJoCo's actuator force / K at the recorded state and voltage."""
    run = paper_runs["paper_r15"]
    m = load_model(supply_v=None)
    d = mujoco.MjData(m)
    idx = ModelIndex(m)
    K = motor_constant()
    for k in (0, 1, 10, 100, 1000, 4000):
        d.qpos[idx.tilt_qpos] = run.tilt_rad[k]
        d.qvel[idx.tilt_dof] = run.tilt_rate_rad_s[k]
        d.qvel[idx.wheel_dof] = run.wheel_speed_rad_s[k]
        d.ctrl[idx.motor] = run.voltage_applied_v[k]
        mujoco.mj_forward(m, d)
        assert run.current_a[k] == pytest.approx(
            d.actuator_force[idx.motor] / K, rel=1e-9, abs=1e-9
        )


def _mechanical_energy(run, params: BikeParameters, k: int) -> float:
    m = load_model(params, supply_v=None)
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    idx = ModelIndex(m)
    d.qpos[idx.tilt_qpos] = run.tilt_rad[k]
    d.qvel[idx.tilt_dof] = run.tilt_rate_rad_s[k]
    d.qvel[idx.wheel_dof] = run.wheel_speed_rad_s[k]
    mujoco.mj_forward(m, d)
    return float(d.energy.sum())


@pytest.mark.parametrize("supply", [None, 15.0])
def test_energy_drawn_balances_copper_loss_and_mechanical_energy(supply) -> None:
    """Supply energy = integral of i^2 R + change of kinetic + potential energy (no friction)."""
    p = BikeParameters()
    cfg = SimConfig(duration_s=2.0, theta0_deg=0.3, supply_v=supply)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="dpp4")
    K, T = motor_constant(p), 1e-3
    U, w = run.voltage_applied_v[:-1], run.wheel_speed_rad_s
    i_start = (U - p.a * K * w[:-1]) / p.R  # current at the start and end of each held period
    i_end = (U - p.a * K * w[1:]) / p.R
    copper = float(np.sum(p.R * (i_start**2 + i_end**2) / 2) * T)
    mech = _mechanical_energy(run, p, -1) - _mechanical_energy(run, p, 0)
    assert run.energy_j > 0
    assert run.energy_j == pytest.approx(copper + mech, rel=2e-3, abs=1e-3)


def _angular_momentum(run, A_total: float, I2: float) -> np.ndarray:
    return A_total * run.tilt_rate_rad_s + I2 * run.wheel_speed_rad_s


def test_push_changes_the_angular_momentum_by_its_moment() -> None:
    """dH/dt = gravity moment + F h cos(theta) about the contact line (the motor is internal)."""
    p = BikeParameters()
    push = Push(time_s=0.05, force_n=8.0, duration_s=0.05, height_m=0.45)
    run = simulate(
        SimConfig(duration_s=0.3, settle_hold_s=0.1, supply_v=None, pushes=(push,)),
        ZERO,
        name="zero",
    )
    H = _angular_momentum(run, p.total_inertia, p.I2)
    assert run.tilt_rad[60] > 0  # a positive force pushes towards +theta
    # gravity moment: trapezoid; the push moment: held on the loop periods [t_k, t_k+1)
    grav = p.gravity_moment * p.g * np.sin(run.tilt_rad)
    ext = np.trapezoid(grav, run.time_s) + np.sum(run.disturbance_torque_nm[:-1]) * 1e-3
    assert H[-1] - H[0] == pytest.approx(ext, rel=2e-3)
    np.testing.assert_allclose(np.sum(run.disturbance_force_n) * 1e-3, 8.0 * 0.05, rtol=1e-12)
    (event,) = [e for e in run.events if e.kind == "push"]
    assert event.time_s == pytest.approx(0.05) and event.data["impulse_n_s"] == pytest.approx(0.4)


def test_short_push_keeps_its_impulse() -> None:
    push = Push(time_s=0.1, force_n=100.0, duration_s=0.0004, height_m=0.3)
    run = simulate(
        SimConfig(duration_s=0.2, settle_hold_s=0.1, supply_v=None, pushes=(push,)),
        ZERO,
        name="zero",
    )
    assert np.sum(run.disturbance_force_n) * 1e-3 == pytest.approx(0.04, rel=1e-12)


def test_offset_payload_adds_its_lean_torque() -> None:
    """Payload m at offset o, height h: inertia m (o^2 + h^2), moment m g (o cos + h sin)."""
    p = BikeParameters()
    load = LoadChange(mass_kg=3.0, height_m=0.4, add_s=0.0, offset_m=0.02)
    run = simulate(
        SimConfig(duration_s=0.3, settle_hold_s=0.1, supply_v=None, loads=(load,)),
        ZERO,
        name="zero",
    )
    assert run.tilt_rad[-1] > 0.0  # the offset is on the +theta side
    A_total = p.total_inertia + 3.0 * (0.02**2 + 0.4**2)
    H = _angular_momentum(run, A_total, p.I2)
    th = run.tilt_rad
    moment = (p.gravity_moment * p.g + 3.0 * p.g * 0.4) * np.sin(th) + 3.0 * p.g * 0.02 * np.cos(th)
    assert H[-1] - H[0] == pytest.approx(np.trapezoid(moment, run.time_s), rel=1e-4)
    np.testing.assert_allclose(run.disturbance_torque_nm, 3.0 * p.g * 0.02 * np.cos(th))
    # the payload body sits at the payload: (0, o, h) on the frame, turned by theta about -x
    c, s = np.cos(th[-1]), np.sin(th[-1])
    np.testing.assert_allclose(run.body_pos_m[-1, 2], [0.0, 0.02 * c + 0.4 * s, 0.4 * c - 0.02 * s])


def test_load_and_wind_events_and_schedule() -> None:
    load = LoadChange(mass_kg=2.0, height_m=0.4, add_s=0.5, remove_s=1.0, offset_m=0.01)
    wind = Wind(start_s=0.2, stop_s=0.7, force_n=1.5, height_m=0.35)
    cfg = SimConfig(duration_s=1.5, supply_v=15.0, loads=(load,), winds=(wind,))
    run = simulate(cfg, controllers.load("paper_dpp4"), name="dpp4")
    times = {e.kind: e.time_s for e in run.events}
    for kind, t in (("wind_on", 0.2), ("wind_off", 0.7), ("load_on", 0.5), ("load_off", 1.0)):
        assert times[kind] == pytest.approx(t)
    t = run.time_s
    on = (t >= 0.2 - 1e-9) & (t < 0.7 - 1e-9)
    np.testing.assert_array_equal(run.disturbance_force_n[on], 1.5)
    np.testing.assert_array_equal(run.disturbance_force_n[~on], 0.0)
    loaded = (t >= 0.5 - 1e-9) & (t < 1.0 - 1e-9)
    torque = run.disturbance_torque_nm
    c = np.cos(run.tilt_rad)
    expected = np.where(on, 1.5 * 0.35, 0.0) * c + np.where(loaded, 2.0 * 9.81 * 0.01, 0.0) * c
    np.testing.assert_allclose(torque, expected, atol=1e-12)
    assert run.outcome in ("balanced", "upright")


def test_same_seed_same_run_other_seed_other_run() -> None:
    cfg = SimConfig(
        duration_s=1.0, theta0_deg=0.2, sensor=SensorConfig(model="imu"), seed=3,
        pushes=(Push(0.3, 5.0, 0.05, 0.4),),
    )  # fmt: skip
    R = controllers.load("paper_dpp4")
    a, b = simulate(cfg, R, name="x"), simulate(cfg, R, name="x")
    c = simulate(dataclasses.replace(cfg, seed=4), R, name="x")
    for field in dataclasses.fields(a):
        va, vb = getattr(a, field.name), getattr(b, field.name)
        if field.name == "wall_s":
            continue
        if isinstance(va, np.ndarray):
            np.testing.assert_array_equal(va, vb)
        else:
            assert va == vb, field.name
    assert not np.array_equal(a.tilt_measured_rad, c.tilt_measured_rad)
    assert not np.array_equal(a.tilt_measured_rad, a.tilt_rad)


def test_imu_run_measures_and_balances() -> None:
    cfg = SimConfig(duration_s=3.0, theta0_deg=0.3, sensor=SensorConfig(model="imu"), seed=1)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="dpp4")
    err = run.tilt_measured_rad - run.tilt_rad
    assert np.sqrt(np.mean(err**2)) < math.radians(0.2)
    # the filter starts from one accelerometer reading: within 4 sigma of its noise, plus the
    # tangential acceleration r theta_ddot (gravity's, at rest) it also sees
    sigma = cfg.loop.sensor.accel_noise_m_s2 / 9.81
    tangential = 0.05 * 42.7 * math.radians(0.3) / 9.81
    assert abs(run.tilt_measured_rad[0] - math.radians(0.3)) < 4 * sigma + 2 * tangential
    speed_err = run.wheel_speed_measured_rad_s - run.wheel_speed_rad_s
    assert np.max(np.abs(speed_err)) < 2 * (2 * np.pi / 100 / 0.02)
    assert run.outcome != "fell"


def test_imu_height_moves_the_accelerometer() -> None:
    """Higher on the frame, the accelerometer feels more of r theta_ddot: a worse estimate."""
    quiet = SensorConfig(
        model="imu", gyro_noise_rad_s=0.0, gyro_bias_rad_s=0.0, accel_noise_m_s2=0.0
    )
    errors = []
    for height in (0.0, 0.05, 0.15):
        sensor = dataclasses.replace(quiet, imu_height_m=height)
        cfg = SimConfig(duration_s=1.0, theta0_deg=0.05, supply_v=None, sensor=sensor)
        run = simulate(cfg, controllers.load("paper_dpp4"), name="dpp4")
        errors.append(float(np.sqrt(np.mean((run.tilt_measured_rad - run.tilt_rad) ** 2))))
    assert errors[0] < errors[1] < errors[2]


def test_one_sample_delay_shifts_the_applied_voltage() -> None:
    cfg = dataclasses.replace(PAPER, duration_s=0.5, delay_samples=1)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="dpp4")
    assert run.voltage_applied_v[0] == 0.0
    np.testing.assert_array_equal(run.voltage_applied_v[1:], run.voltage_cmd_v[:-1])


def test_supply_clips_the_applied_voltage() -> None:
    cfg = dataclasses.replace(PAPER, duration_s=0.5, supply_v=12.0)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="dpp4")
    assert np.max(np.abs(run.voltage_applied_v)) == 12.0
    clipped = np.abs(run.voltage_cmd_v) > 12.0
    np.testing.assert_array_equal(
        run.voltage_applied_v[clipped], 12.0 * np.sign(run.voltage_cmd_v[clipped])
    )
    assert run.saturated_fraction == pytest.approx(np.mean(clipped))


def test_huge_gain_diverges_without_reset() -> None:
    crazy = control.ss([], [], [], [[-1e12]])
    run = simulate(PAPER, crazy, name="crazy")
    assert run.outcome == "diverged"
    # 1.7e10 V at t = 0: MuJoCo flags the control (and would zero it); the loop stops at once
    assert run.time_s.size == 1 and np.all(np.isfinite(run.tilt_rad))
    assert run.fall_time_s is None and run.settling_time_s is None
    kinds = [e.kind for e in run.events]
    assert "diverged" in kinds and kinds[-1] == "outcome"
    (event,) = [e for e in run.events if e.kind == "diverged"]
    assert "BADCTRL" in event.message


def test_zoh_is_selectable_and_close() -> None:
    R = controllers.load("paper_dpp4")
    a = simulate(dataclasses.replace(PAPER, duration_s=2.0), R, name="t")
    b = simulate(dataclasses.replace(PAPER, duration_s=2.0, discretization="zoh"), R, name="z")
    assert b.outcome != "fell"
    assert not np.array_equal(a.tilt_rad, b.tilt_rad)
    assert np.max(np.abs(a.tilt_rad - b.tilt_rad)) < 0.1 * math.radians(1.0)


def test_keyboard_interrupt_returns_the_partial_run() -> None:
    def stop(fraction: float) -> None:
        if fraction >= 0.5:
            raise KeyboardInterrupt

    with pytest.raises(SimulationInterrupted) as info:
        simulate(PAPER, controllers.load("paper_dpp4"), name="dpp4", progress=stop)
    partial = info.value.partial
    assert 2000 < partial.time_s.size < 3000
    assert partial.tilt_rad.shape == partial.time_s.shape == partial.current_a.shape
    assert partial.body_pos_m.shape[0] == partial.time_s.size
    assert partial.outcome in OUTCOMES and partial.events[-1].data["interrupted"] is True


def test_progress_is_reported() -> None:
    seen: list[float] = []
    simulate(dataclasses.replace(PAPER, duration_s=0.5), ZERO, name="zero", progress=seen.append)
    assert seen[-1] == 1.0 and len(seen) > 50 and seen == sorted(seen)


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"physics_dt_s": 0.0003}, "simulation.physics_dt_s"),
        ({"delay_samples": 2}, "simulation.delay_samples"),
        ({"discretization": "euler"}, "simulation.discretization"),
        ({"duration_s": -1.0}, "simulation.duration_s"),
        ({"supply_v": 0.0}, "simulation.supply_v"),
        ({"theta0_deg": 40.0}, "simulation.theta0_deg"),
        ({"pushes": (Push(1.0, 1.0, 0.0, 0.3),)}, "push.0.duration_s"),
        ({"loads": (LoadChange(1.0, 0.3, 2.0, 1.0),)}, "load.0.remove_s"),
    ],
)
def test_bad_configurations_are_input_errors(change: dict, key: str) -> None:
    """The config validates itself (one validator): the error comes before any simulation."""
    with pytest.raises(InputError) as info:
        dataclasses.replace(PAPER, **change)
    assert info.value.key == key
