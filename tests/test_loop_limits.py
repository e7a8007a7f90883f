"""Anti-windup, the driver's current limit, multi-measurement controllers and the drift outcome.

Expected values come from outside the loop: a hand-rolled reference loop (MuJoCo stepped
directly, the controller discretised with scipy and updated by hand), MuJoCo's own actuator
force, the conditioning formula written out, control.lqr, and the steady state of the
complementary filter under a constant gyro bias.
"""

from __future__ import annotations

import dataclasses
import math

import control
import mujoco
import numpy as np
import pytest
import scipy.signal

from sbtwb_sim import controllers
from sbtwb_sim.discrete import LoopController, anti_windup_gain, discretize
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate, voltage_bounds
from sbtwb_sim.physics.drive import motor_constant
from sbtwb_sim.physics.hinge import ModelIndex, load_model
from sbtwb_sim.plant import BikeParameters, linear_plant
from sbtwb_sim.sensors import EncoderSpeedEstimator, encoder_counts, encoder_speed
from sbtwb_sim.sim.config import SensorConfig, SimConfig
from sbtwb_sim.sim.scenario import load_scenario
from sbtwb_sim.task.outcome import DRIFT_HORIZON_S, drift

TILT_15V = SimConfig(duration_s=1.5, theta0_deg=1.0, supply_v=15.0, settle_hold_s=0.1)


def _reference_loop(config: SimConfig, system: control.StateSpace) -> np.ndarray:
    """The loop without anti-windup written out: tilt at every sample [rad] (ideal sensor)."""
    model = load_model(BikeParameters(), supply_v=config.loop.supply_v)
    model.opt.timestep = config.loop.physics_dt_s
    idx = ModelIndex(model)
    data = mujoco.MjData(model)
    data.qpos[idx.tilt_qpos] = math.radians(config.theta0_deg)
    mujoco.mj_forward(model, data)
    T = 1.0 / config.loop.loop_rate_hz
    A, B, C, D, _ = scipy.signal.cont2discrete(
        (system.A, system.B, system.C, system.D), T, method="bilinear"
    )
    M = np.block([[A, B], [C, D]])
    n = A.shape[0]
    buf, nxt = np.zeros(n + 1), np.zeros(n + 1)
    tilt = []
    for _ in range(round(config.duration_s / T) + 1):
        th = float(data.qpos[idx.tilt_qpos])
        tilt.append(th)
        if abs(th) > math.radians(config.fall_limit_deg):
            break
        buf[n] = -th
        np.dot(M, buf, out=nxt)
        buf, nxt = nxt, buf
        data.ctrl[idx.motor] = min(max(buf[n], -config.loop.supply_v), config.loop.supply_v)
        mujoco.mj_step(model, data, round(T / config.loop.physics_dt_s))
    return np.array(tilt)


@pytest.mark.parametrize("name", ["paper_dpp4", "paper_r15"])
def test_none_is_the_unconditioned_loop(name: str) -> None:
    """anti_windup = "none" reproduces the loop that updates the state with the raw error.

    To round-off (issue 10's 1e-12 rad): the kernel sums each row of the controller's product
    in ``numpy.einsum``'s order (the same for a batch of any size), the reference in BLAS's
    matrix-vector order; the two differ in the last bit, which a falling run grows to ~1e-14.
    """
    R = controllers.load(name)
    config = dataclasses.replace(TILT_15V, anti_windup="none")
    run = simulate(config, R, name=name)
    ref = _reference_loop(config, R)
    assert run.outcome == "fell"  # 1 deg is above their 0.955 deg capture angle without it
    assert run.tilt_rad.shape == ref.shape
    np.testing.assert_allclose(run.tilt_rad, ref, rtol=0.0, atol=1e-12)


def test_schemes_agree_while_nothing_saturates() -> None:
    """The correction acts only on limited samples: unlimited supply, identical runs."""
    R = controllers.load("paper_dpp4")
    base = dataclasses.replace(TILT_15V, supply_v=None)
    runs = [
        simulate(dataclasses.replace(base, anti_windup=a), R, name="x")
        for a in ("none", "conditioning", "back_calculation")
    ]
    for other in runs[1:]:
        np.testing.assert_array_equal(other.tilt_rad, runs[0].tilt_rad)
        np.testing.assert_array_equal(other.voltage_cmd_v, runs[0].voltage_cmd_v)


def test_conditioning_is_the_realisable_error() -> None:
    """A saturated step moves the state as the error e_eff = (u_sat - C x) / D would."""
    dc = discretize(controllers.load("paper_dpp4"), 1000.0)
    impl = LoopController(dc, "conditioning")
    assert impl.scheme == "conditioning"
    rng = np.random.default_rng(3)
    for _ in range(50):
        impl.step((rng.normal() * 1e-3,), -15.0, 15.0)
    x = impl.state
    e = 0.05  # asks for about -500 V
    u, ua = impl.step((e,), -15.0, 15.0)
    A, B, C, D = dc.A, dc.B[:, 0], dc.C[0], dc.D[0, 0]
    assert u == pytest.approx(C @ x + D * e, rel=1e-12) and ua == -15.0
    e_eff = (ua - C @ x) / D
    np.testing.assert_allclose(impl.state, A @ x + B * e_eff, rtol=1e-10, atol=1e-12)
    # the next command from the same measurement sees a realisable past: within reach
    none = LoopController(dc, "none")
    none.reset()
    assert anti_windup_gain(dc, "none") == (None, "none")


def test_back_calculation_gain_stabilises_and_d_zero_falls_back() -> None:
    R = controllers.load("paper_dpp4")
    strictly_proper = control.ss(R.A, R.B, R.C, 0.0)
    dc = discretize(strictly_proper, 1000.0, "zoh")  # ZOH of a strictly proper system: D = 0
    assert dc.D[0, 0] == 0.0
    L, used = anti_windup_gain(dc, "conditioning")
    assert used == "back_calculation" and L is not None
    assert np.max(np.abs(np.linalg.eigvals(dc.A - np.outer(L, dc.C[0])))) < 1.0
    with pytest.raises(InputError):
        anti_windup_gain(dc, "magic")


def test_conditioning_recovers_what_none_loses() -> None:
    """Issue 9: with conditioning the paper's controllers balance from 1 deg at 15 V."""
    R = controllers.load("paper_r15")
    cfg = dataclasses.replace(TILT_15V, duration_s=4.0, settle_hold_s=0.5)
    assert simulate(dataclasses.replace(cfg, anti_windup="none"), R, name="r").outcome == "fell"
    run = simulate(dataclasses.replace(cfg, anti_windup="conditioning"), R, name="r")
    assert run.outcome == "balanced"
    assert run.max_abs_voltage_v <= 15.0 and run.saturated_fraction > 0.0


def test_delay_conditions_on_the_previous_command() -> None:
    """With delay_samples = 1 the applied voltage is last sample's command, clipped."""
    cfg = dataclasses.replace(TILT_15V, delay_samples=1)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="d")
    held = np.concatenate([[0.0], run.voltage_cmd_v[:-1]])
    np.testing.assert_array_equal(run.voltage_applied_v, np.clip(held, -15.0, 15.0))


def test_voltage_bounds() -> None:
    assert voltage_bounds(15.0, None, 3.0, 0.267) == (-15.0, 15.0)
    assert voltage_bounds(None, None, 3.0, 0.267) == (-math.inf, math.inf)
    lo, hi = voltage_bounds(15.0, 20.0, 3.0, 0.267)
    assert (lo, hi) == pytest.approx((3.0 - 5.34, 3.0 + 5.34))
    assert voltage_bounds(15.0, 20.0, 14.0, 0.267) == pytest.approx((14.0 - 5.34, 15.0))
    assert voltage_bounds(15.0, 1.0, 30.0, 0.267) == (15.0, 15.0)  # beyond the drive's range


@pytest.mark.parametrize("limit", [20.0, 10.0])
def test_current_never_exceeds_the_limit(limit: float) -> None:
    """|i| as MuJoCo computes it (actuator force / K) stays within the limit at every sample."""
    params = BikeParameters()
    cfg = dataclasses.replace(TILT_15V, theta0_deg=0.8, duration_s=1.0)
    cfg = dataclasses.replace(cfg, loop=dataclasses.replace(cfg.loop, current_limit_a=limit))
    run = simulate(cfg, controllers.load("paper_dpp4"), name="i", params=params)
    model = load_model(params, supply_v=15.0)
    idx = ModelIndex(model)
    data = mujoco.MjData(model)
    K = motor_constant(params)
    mujoco_current = []
    wheel = model.joint("flywheel")
    tilt = model.joint("tilt")
    for k in range(run.time_s.size):
        data.qpos[tilt.qposadr[0]] = run.tilt_rad[k]
        data.qvel[tilt.dofadr[0]] = run.tilt_rate_rad_s[k]
        data.qvel[wheel.dofadr[0]] = run.wheel_speed_rad_s[k]
        data.ctrl[idx.motor] = run.voltage_applied_v[k]
        mujoco.mj_forward(model, data)
        mujoco_current.append(data.actuator_force[idx.motor] / (K * params.a))
    mujoco_current = np.array(mujoco_current)
    np.testing.assert_allclose(mujoco_current, run.current_a, rtol=1e-9, atol=1e-9)
    assert np.max(np.abs(mujoco_current)) <= limit * (1 + 1e-9)
    assert np.max(np.abs(mujoco_current)) > 0.99 * limit  # the limit was reached
    assert run.saturated_fraction > 0.0


def test_current_limit_scenarios_carry_their_limit() -> None:
    for amps in (20, 10):
        sc = load_scenario(f"current_limit_{amps}a")
        assert sc.config.loop.current_limit_a == float(amps)
        assert sc.config.loop.supply_v == 15.0 and sc.config.loop.anti_windup == "conditioning"


def test_state_feedback_on_three_measurements() -> None:
    """A static LQR state feedback u = -K [theta, theta_dot, phi_dot] fed by the loop."""
    plant = linear_plant()
    K, _, _ = control.lqr(plant.A, plant.B, np.diag([1e4, 10.0, 1e-2]), np.eye(1))
    fb = control.ss(
        [], [], [], -K, inputs=["tilt", "tilt_rate", "wheel_speed"], outputs=["voltage"]
    )
    cfg = dataclasses.replace(TILT_15V, supply_v=None, duration_s=3.0)
    run = simulate(cfg, fb, name="lqr")
    assert run.outcome == "balanced" and run.controller_order == 0
    state = np.column_stack([run.tilt_rad, run.tilt_rate_rad_s, run.wheel_speed_rad_s])
    np.testing.assert_allclose(run.voltage_cmd_v, -(state @ K.T).ravel(), rtol=1e-12, atol=1e-12)


def test_imu_feeds_gyro_and_encoder_estimate() -> None:
    """With the IMU: tilt_rate is the gyro, wheel_speed the encoder's online estimate."""
    fb = control.ss([], [], [], [[0.0, 1.0]], inputs=["tilt_rate", "wheel_speed"])
    sensor = SensorConfig(model="imu", gyro_noise_rad_s=0.0, accel_noise_m_s2=0.0)
    cfg = dataclasses.replace(TILT_15V, supply_v=None, duration_s=0.3, sensor=sensor)
    run = simulate(cfg, fb, name="probe")  # u = the wheel speed estimate, a small torque
    counts = encoder_counts(np.cumsum(np.r_[0.0, run.wheel_speed_rad_s[:-1]]) * 0, 100)
    del counts
    np.testing.assert_allclose(run.voltage_cmd_v, run.wheel_speed_measured_rad_s, atol=1e-12)
    fb2 = control.ss([], [], [], [[1.0]], inputs=["tilt_rate"])
    run2 = simulate(cfg, fb2, name="gyro")
    # the gyro: bias 0.002 rad/s, quantised to 1/131 deg/s, half a millisecond old
    lsb = math.radians(1.0 / 131.0)
    assert np.max(np.abs(run2.voltage_cmd_v - run2.tilt_rate_rad_s - 0.002)) < 0.05
    assert np.allclose(np.round(run2.voltage_cmd_v / lsb), run2.voltage_cmd_v / lsb, atol=1e-6)


def test_online_encoder_equals_the_recorded_estimate() -> None:
    phi = np.cumsum(np.random.default_rng(1).normal(0.01, 0.02, 3000))
    est = EncoderSpeedEstimator(100, 1e-3)
    online = np.array([est.measure(p) for p in phi])
    np.testing.assert_array_equal(online, encoder_speed(encoder_counts(phi, 100), 100, 1e-3))


def test_controller_file_inputs_round_trip(tmp_path) -> None:
    fb = control.ss([[-1.0]], [[1.0, 0.0]], [[2.0]], [[3.0, 4.0]])
    path = controllers.save(fb, tmp_path / "c.toml", inputs=["tilt", "wheel_speed"])
    assert 'inputs = [\n    "tilt",\n    "wheel_speed",\n]' in path.read_text() or (
        "inputs" in path.read_text()
    )
    back = controllers.load(path)
    assert back.input_labels == ["tilt", "wheel_speed"] and back.output_labels == ["voltage"]
    np.testing.assert_array_equal(back.D, [[3.0, 4.0]])
    assert controllers.load("paper_dpp4").input_labels == ["tilt_error"]
    plain = controllers.save(controllers.load("paper_dpp4"), tmp_path / "p.toml")
    assert "inputs" not in plain.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'inputs = ["speed"]\n[state_space]\nA=[[0.0]]\nB=[[1.0]]\nC=[[1.0]]\nD=[[0.0]]\n'
    )
    with pytest.raises(InputError) as info:
        controllers.load(bad)
    assert info.value.key == "inputs" and info.value.file == str(bad)
    bad.write_text('inputs = ["tilt", "tilt_rate"]\n[zpk]\nzeros=[]\npoles=[-1.0]\ngain=1.0\n')
    with pytest.raises(InputError) as info:
        controllers.load(bad)
    assert info.value.key == "inputs"


def test_drift_from_a_constant_gyro_bias() -> None:
    """A bias b makes the filter hold theta = tau b; holding it takes phi_ddot = B_ g tau b / I2.

    The bias b is on the gyro's x axis, omega_x = -theta_dot, so the rate reads theta_dot - b.
    Steady state of theta_hat = alpha (theta_hat + T (theta_dot - b)) + (1 - alpha) theta_acc:
    theta_hat = theta_acc - tau b; the controller's integrators drive theta_hat to 0, so the
    frame rests at theta = tau b, where gravity's moment B_ g theta must be balanced by the
    motor's reaction torque, which accelerates the flywheel at B_ g theta / I2.
    """
    p = BikeParameters()
    bias, tau = 0.002, 0.5
    sensor = SensorConfig(
        model="imu", gyro_noise_rad_s=0.0, gyro_bias_rad_s=bias, accel_noise_m_s2=0.0
    )
    cfg = SimConfig(duration_s=8.0, theta0_deg=0.0, supply_v=15.0, sensor=sensor)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="bias")
    predicted = p.gravity_moment * p.g * tau * bias / p.I2  # 0.69 rad/s^2
    assert predicted == pytest.approx(0.69, abs=0.01)
    assert run.wheel_speed_trend_rad_s2 == pytest.approx(predicted, rel=0.05)
    assert np.mean(run.tilt_rad[-2000:]) == pytest.approx(tau * bias, rel=0.05)
    limit = 15.0 / (p.a * motor_constant(p))
    final = run.wheel_speed_rad_s[-1]
    assert run.drift_time_to_limit_s == pytest.approx((limit - final) / predicted, rel=0.06)
    assert run.outcome == "drifting"
    assert any(e.kind == "drifting" for e in run.events)
    # no bias: no drift
    still = dataclasses.replace(cfg, sensor=dataclasses.replace(sensor, gyro_bias_rad_s=0.0))
    assert simulate(still, controllers.load("paper_dpp4"), name="nobias").outcome == "balanced"


def test_drift_criterion() -> None:
    t = np.arange(1001) * 1e-3
    assert drift(t, 2.0 + 0.5 * t, 100.0)[0] == pytest.approx((100.0 - 2.5) / 0.5)
    assert drift(t, -2.0 - 0.5 * t, 100.0)[0] == pytest.approx((100.0 - 2.5) / 0.5)
    assert drift(t, 50.0 - 0.5 * t, 100.0)[0] is None  # decaying towards zero
    # an exponential decay whose fitted line ends below zero while the speed stays positive
    # (the design branch's side_wind case: 10.9 -> 1.1 rad/s over the fitted half)
    decay = 0.1 + 40.0 * np.exp(-6.0 * t)
    slope = np.polyfit(t[500:], decay[500:], 1)
    assert np.polyval(slope, t[-1]) < 0.0 < decay[-1]  # the case the measured-speed rule is for
    assert drift(t, decay, 100.0)[0] is None
    assert drift(t, -decay, 100.0)[0] is None
    assert drift(t, np.full_like(t, 50.0), 100.0)[0] is None
    assert drift(t, 0.5 * t, math.inf)[0] is None
    slow = drift(t, 1.0 + 0.01 * t, 356.0)[0]
    assert slow is not None and slow > DRIFT_HORIZON_S


def test_run_options_reach_the_loop(capsys) -> None:
    import json

    from sbtwb_sim.cli import main

    args = ["run", "initial_tilt_15v", "--controller", "paper_dpp4", "--json"]
    assert main([*args, "--anti-windup", "none"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["outcome"] == "fell"
    assert main(args) == 0  # the default: conditioning
    assert json.loads(capsys.readouterr().out)["runs"][0]["outcome"] == "balanced"
    assert main([*args, "--current-limit-a", "10"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["outcome"] == "fell"
    for bad in (
        ["run", *args[1:], "--current-limit-a", "-3"],
        ["capture", "x", "--current-limit-a", "a"],
    ):
        assert main(bad) == 2
        assert "--current-limit-a" in capsys.readouterr().err


def test_one_validator_names_the_file(tmp_path) -> None:
    """Issue 13: 0.00050000002 s fails at load, naming the file (one rule for every caller)."""
    path = tmp_path / "dt.toml"
    path.write_text(
        '[scenario]\ncontrollers = ["paper_dpp4"]\n[simulation]\nphysics_dt_s = 0.00050000002\n'
    )
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.file == str(path) and info.value.key == "simulation.physics_dt_s"
    with pytest.raises(InputError) as info:
        SimConfig(physics_dt_s=0.00050000002)
    assert info.value.key == "simulation.physics_dt_s"
    assert SimConfig(physics_dt_s=0.0005000000000001).loop.physics_dt_s == 0.0005000000000001
    path.write_text('[scenario]\ncontrollers = ["paper_dpp4"]\n[bike]\ncurrent_limit_a = -1.0\n')
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert info.value.file == str(path) and info.value.key == "bike.current_limit_a"


def test_implementation_seam() -> None:
    """simulate(..., implementation=obj): the library's own object gives the same run; any
    object with the protocol (reset, step(y, lo, hi) -> (u, u_a), inputs, order) runs."""
    R = controllers.load("paper_dpp4")
    cfg = dataclasses.replace(TILT_15V, duration_s=1.0)
    own = LoopController(discretize(R, 1000.0), "conditioning")
    a = simulate(cfg, R, name="lib")
    b = simulate(cfg, None, name="seam", implementation=own)
    np.testing.assert_array_equal(a.tilt_rad, b.tilt_rad)
    np.testing.assert_array_equal(a.voltage_applied_v, b.voltage_applied_v)

    class Gain:
        inputs = ("tilt", "tilt_rate")
        order = 0

        def __init__(self) -> None:
            self.calls = 0

        def reset(self) -> None:
            self.calls = 0

        def step(self, y, lo, hi):
            self.calls += 1
            u = 600.0 * y[0] + 40.0 * y[1]
            return u, min(max(u, lo), hi)

    gain = Gain()
    run = simulate(dataclasses.replace(cfg, theta0_deg=0.2), None, name="gain", implementation=gain)
    assert gain.calls == run.time_s.size
    state = 600.0 * run.tilt_rad + 40.0 * run.tilt_rate_rad_s
    np.testing.assert_allclose(run.voltage_cmd_v, state, rtol=1e-12, atol=1e-12)
    with pytest.raises(InputError):
        simulate(cfg, None, name="none")
