"""Stability of every shipped scenario with each of its controllers, against measured outcomes.

The table below is the one place that says what each run does. Every entry was measured with
``sbtwb run SCENARIO`` (mujoco 4.0.1, the model of ``models/sbtwb.xml``, 1 kHz Tustin loop, 0.5 ms
physics, the scenario file's seed) on 2026-12-13; the comment gives the figures of that run
(max |theta|, settling time or fall, max |U|, share of samples saturated). These are
measurements, not wishes: if the physics changes, re-measure and update the table with a reason.

Since issue 9 the loop's default is ``anti_windup = "conditioning"``. The rows it changes were
re-measured (mujoco 4.1.0, 2026-12-16) and each has an independent source: the 15 V initial-tilt
and push-sweep rows equal the outcome of the *linear* model of eq. (5) (ZOH at 1 kHz) under the
same Tustin controller with U clipped to 15 V and the conditioning written out
(:func:`_linear_saturated_outcome`, checked below for every row of those two scenarios); the
sensor_noise rows are ``drifting`` because the gyro bias b = 0.002 rad/s makes a tilt-only
controller hold theta = tau b, which takes a steady flywheel acceleration B_ g tau b / I2 =
0.69 rad/s^2, about 510 s to the 356 rad/s back-EMF limit, inside the 3600 s drift horizon
(derived and tested in tests/test_loop_limits.py). Without anti-windup ("none") the old table
holds: 1 deg at 15 V is above the paper controllers' 0.955 deg capture angle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from sbtwb_sim import controllers
from sbtwb_sim.plant import BikeParameters, plant_matrices
from sbtwb_sim.sim.loop import simulate
from sbtwb_sim.sim.scenario import available, load_scenario

# (scenario, controller, sweep value or None) -> outcome
EXPECTED: dict[tuple[str, str, float | None], str] = {
    # paper_initial_tilt: 1 deg, unlimited U, ideal sensor (Figs. 5, 6, 8, 9)
    ("paper_initial_tilt", "paper_r15", None): "balanced",  # 1.000 deg, settles 1.44 s, 178 V
    ("paper_initial_tilt", "paper_dpp5", None): "balanced",  # 1.000 deg, settles 1.44 s, 178 V
    ("paper_initial_tilt", "paper_dpp4", None): "balanced",  # 1.000 deg, settles 1.85 s, 178 V
    ("paper_initial_tilt", "paper_dpp3", None): "fell",  # unstable loop (Fig. 6), 946 V at the fall
    ("paper_initial_tilt", "paper_bt4", None): "fell",  # the paper's R_rb: falls (Fig. 8), 1298 V
    ("paper_initial_tilt", "paper_schur4", None): "fell",  # the paper's R_rc: falls (Fig. 8)
    # initial_tilt_15v: the same from 1 deg with U clipped to 15 V (the linear loop asks 185 V
    # at t = 0). Without anti-windup every controller loses the bike (capture angle 0.955 deg);
    # with conditioning (the default) R15, DPP5 and DPP4 balance (capture angle 1.83 deg), as the
    # linear saturated model predicts; DPP3 is unstable in closed loop and falls.
    ("initial_tilt_15v", "paper_r15", None): "balanced",  # settles 0.74 s, 3.3 % saturated
    ("initial_tilt_15v", "paper_dpp5", None): "balanced",  # settles 0.74 s, 3.4 % saturated
    ("initial_tilt_15v", "paper_dpp4", None): "balanced",  # settles 1.08 s, 3.2 % saturated
    ("initial_tilt_15v", "paper_dpp3", None): "fell",  # fell, 97.3 % saturated
    # current_limit_20a / _10a: 0.5 deg, 15 V, the driver limited to 20 A / 10 A; capture angles
    # with conditioning 0.634 deg at 20 A and 0.313 deg at 10 A (measured); the static torque
    # bounds asin(Km I / (B_ g)) are 2.12 and 1.06 deg
    ("current_limit_20a", "paper_r15", None): "balanced",
    ("current_limit_20a", "paper_dpp5", None): "balanced",
    ("current_limit_20a", "paper_dpp4", None): "balanced",
    ("current_limit_10a", "paper_r15", None): "fell",
    ("current_limit_10a", "paper_dpp5", None): "fell",
    ("current_limit_10a", "paper_dpp4", None): "fell",
    # push: 5 N for 0.1 s at 0.4 m, 15 V
    ("push", "paper_r15", None): "balanced",  # 2.26 deg, settles 3.55 s, 5.6 % saturated
    ("push", "paper_dpp5", None): "balanced",  # 2.26 deg, settles 3.49 s, 5.6 % saturated
    ("push", "paper_dpp4", None): "balanced",  # 2.30 deg, settles 3.95 s, 6.0 % saturated
    # side_wind: 2 N at 0.3 m from 1 s to 4 s, 15 V, 10 s
    ("side_wind", "paper_r15", None): "balanced",  # 0.77 deg, 6.6 V, flywheel ends at 55 rad/s
    ("side_wind", "paper_dpp5", None): "balanced",  # 0.77 deg, 6.6 V
    ("side_wind", "paper_dpp4", None): "balanced",  # 0.78 deg, 6.6 V
    # load_change: 2 kg at 0.4 m, 0.02 m off-centre, on 1 s, off 4 s, 15 V, 10 s
    ("load_change", "paper_r15", None): "balanced",  # 0.66 deg, 6.2 V
    ("load_change", "paper_dpp5", None): "balanced",  # 0.66 deg, 6.3 V
    ("load_change", "paper_dpp4", None): "balanced",  # 1.23 deg, reaches 15 V (1.2 % saturated)
    # sensor_noise: 0.5 deg, IMU at 0.05 m (noise, bias, complementary filter), seed 1, 15 V:
    # theta is held (0.50 deg peak), the flywheel drifts at 0.66 rad/s^2 (538 s to the limit)
    ("sensor_noise", "paper_r15", None): "drifting",
    ("sensor_noise", "paper_dpp5", None): "drifting",
    ("sensor_noise", "paper_dpp4", None): "drifting",
    # push_sweep: push of F N for 0.1 s at 0.4 m, 15 V: with conditioning both controllers hold
    # up to 6 N (without anti-windup up to 4 N) and fall from 8 N, as the linear saturated model
    # predicts
    ("push_sweep", "paper_r15", 0.0): "balanced",  # nothing happens
    ("push_sweep", "paper_dpp4", 0.0): "balanced",
    ("push_sweep", "paper_r15", 2.0): "balanced",  # 0.48 deg, 8.7 V, never saturated
    ("push_sweep", "paper_dpp4", 2.0): "balanced",  # 0.50 deg, 8.7 V
    ("push_sweep", "paper_r15", 4.0): "balanced",  # 0.97 deg, 1.3 % saturated
    ("push_sweep", "paper_dpp4", 4.0): "balanced",  # 1.01 deg, 1.3 % saturated
    ("push_sweep", "paper_r15", 6.0): "balanced",  # 2.31 deg, 10 % saturated
    ("push_sweep", "paper_dpp4", 6.0): "balanced",  # 2.35 deg, 12.7 % saturated
    ("push_sweep", "paper_r15", 8.0): "fell",
    ("push_sweep", "paper_dpp4", 8.0): "fell",
    ("push_sweep", "paper_r15", 10.0): "fell",
    ("push_sweep", "paper_dpp4", 10.0): "fell",
    ("push_sweep", "paper_r15", 20.0): "fell",
    ("push_sweep", "paper_dpp4", 20.0): "fell",
    ("push_sweep", "paper_r15", 40.0): "fell",
    ("push_sweep", "paper_dpp4", 40.0): "fell",
}


def _shipped_runs() -> set[tuple[str, str, float | None]]:
    runs = set()
    for name in available():
        scenario = load_scenario(name)
        for variant in scenario.variants:
            for ctrl in scenario.controllers:
                runs.add((name, ctrl, variant.sweep_value))
    return runs


def test_table_covers_every_shipped_run() -> None:
    assert set(EXPECTED) == _shipped_runs()


@pytest.mark.parametrize(("scenario", "controller", "value"), sorted(EXPECTED, key=str))
def test_outcome(scenario: str, controller: str, value: float | None) -> None:
    sc = load_scenario(scenario)
    (variant,) = [v for v in sc.variants if v.sweep_value == value]
    result = simulate(
        variant.config, controllers.load(controller), name=controller, params=sc.params
    )
    expected = EXPECTED[(scenario, controller, value)]
    assert result.outcome == expected, (
        f"{scenario}/{controller}/{value}: {result.outcome} "
        f"(max {result.max_abs_tilt_deg:.3f} deg, {result.saturated_fraction:.1%} saturated)"
    )
    if expected == "fell":
        assert result.fall_time_s is not None and result.max_abs_tilt_deg > sc.config.fall_limit_deg
    if expected == "balanced":
        assert result.max_abs_tilt_deg < sc.config.fall_limit_deg


def _linear_saturated_outcome(
    R: object, theta0_deg: float, supply_v: float, push: tuple[float, float, float, float] | None
) -> str:
    """The outcome on the linear model of eq. (5), written out independently of the loop.

    The plant is discretised exactly (ZOH at 1 kHz, with the voltage and a disturbance moment
    about the contact line as inputs), the controller by Tustin (scipy); U is clipped to the
    supply and the controller's state is conditioned by e_eff = (u_sat - C z) / D. Balanced:
    |theta| <= 0.1 deg over the last 0.5 s of 5 s; fell: |theta| > 30 deg.
    """
    p = BikeParameters()
    A, B, _, _ = plant_matrices(p)
    j = p.total_inertia - p.I2
    big = np.zeros((5, 5))
    big[:3, :3] = A
    big[:3, 3] = B[:, 0]
    big[:3, 4] = [0.0, 1.0 / j, -1.0 / j]
    E = scipy.linalg.expm(big * 1e-3)
    Ad, Bd, Md = E[:3, :3], E[:3, 3], E[:3, 4]
    cA, cB, cC, cD, _ = scipy.signal.cont2discrete(
        (R.A, R.B, R.C, R.D),
        1e-3,
        method="bilinear",  # type: ignore[attr-defined]
    )
    cB, cC, cD = cB[:, 0], cC[0], cD[0, 0]
    x = np.array([math.radians(theta0_deg), 0.0, 0.0])
    z = np.zeros(cA.shape[0])
    tilt = np.empty(5001)
    for k in range(5001):
        tilt[k] = x[0]
        if abs(x[0]) > math.radians(30.0):
            return "fell"
        e = -x[0]
        u = cC @ z + cD * e
        ua = min(max(u, -supply_v), supply_v)
        if ua != u:
            e = (ua - cC @ z) / cD
        z = cA @ z + cB * e
        m = 0.0
        if push is not None and push[0] - 1e-9 <= k * 1e-3 < push[0] + push[2] - 1e-9:
            m = push[1] * push[3]
        x = Ad @ x + Bd * ua + Md * m
    return "balanced" if np.all(np.abs(tilt[-501:]) <= math.radians(0.1)) else "upright"


_LINEAR_ROWS = sorted((k for k in EXPECTED if k[0] in ("initial_tilt_15v", "push_sweep")), key=str)


@pytest.mark.parametrize(("scenario", "controller", "value"), _LINEAR_ROWS)
def test_linear_saturated_model_agrees(scenario: str, controller: str, value: float | None) -> None:
    """The independent source of the 15 V rows: the linear model with the same saturation."""
    sc = load_scenario(scenario)
    (variant,) = [v for v in sc.variants if v.sweep_value == value]
    cfg = variant.config
    assert cfg.anti_windup == "conditioning" and cfg.supply_v is not None
    push = None
    if cfg.pushes:
        (p,) = cfg.pushes
        push = (p.time_s, p.force_n, p.duration_s, p.height_m)
    R = controllers.load(controller)
    expected = EXPECTED[(scenario, controller, value)]
    assert _linear_saturated_outcome(R, cfg.theta0_deg, cfg.supply_v, push) == expected
