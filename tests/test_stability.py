"""Stability of every shipped scenario with each of its controllers, each outcome from a source
independent of MuJoCo.

Each row of :data:`ROWS` says what one run does (``expected``), which loop options it runs with
(``options``, applied over the scenario file's; empty: the file as shipped) and where the expected
outcome comes from (``sources``), each source checked by a test of its own:

``LINEAR``
    The linear closed loop's verdict (:func:`sbtwb_sim.analysis.verdict`, eq. 5 with the
    continuous controller): stable -> ``balanced``, unstable -> ``fell``. It applies where the
    linear model is the right reference: unlimited U, ideal sensor, no disturbance (the
    validation shows MuJoCo matches the discrete linear loop to ~5e-7 NRMS there).
``LINEAR_SATURATED``
    The linear model of eq. (5) (ZOH at 1 kHz, the push as a moment input) under the Tustin
    controller with U clipped to 15 V and the conditioning written out
    (:func:`_linear_saturated_outcome`, from the loop branch): for the 15 V initial-tilt and
    push-sweep rows with the default ``anti_windup = "conditioning"``.
``ODE``
    An independent simulation: the nonlinear Lagrange ODE of the bicycle (``tests/lagrange_ode.py``:
    eq. 2-3 written out, RK4, checked against scipy's ``solve_ivp`` and against eq. 5) in the
    same loop (discretised controller, clip, delay, disturbances, sensor model), judged by the
    outcome rules of ``scenarios/README.md``. Where a row is near a boundary, ``margin`` names the
    decisive key and a factor: the ODE must give the same outcome with the key moved by that
    factor towards the boundary (the stated margin). The ODE's boundaries, measured with it:
    without anti-windup the 15 V capture angle is 0.958-0.966 deg for R15, DPP5, DPP4 (the rows
    start at 1 deg), DPP3 falls even from 0.5 deg, and push_sweep gives up between 5.03 and
    5.06 N (rows at 4 and 6 N).

The ``note`` of a row gives MuJoCo's figures for the reader (mujoco 4.1.0, measured 2026-12-16):
max |theta|, max |U|, saturation. Rows are keyed by ``(scenario, controller, sweep value,
options)``: a row for another loop option (e.g. ``anti_windup = "conditioning"``) is a new row with
its own expected outcome and source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from lagrange_ode import rhs, simulate_ode

from sbtwb_sim import controllers
from sbtwb_sim.analysis import verdict
from sbtwb_sim.loop import simulate
from sbtwb_sim.plant import BikeParameters, linear_plant, plant_matrices
from sbtwb_sim.sim.config import SimConfig
from sbtwb_sim.sim.scenario import available, load_scenario

LINEAR = "linear verdict"
ODE = "independent ODE"
LINEAR_SATURATED = "linear saturated model"

NO_ANTI_WINDUP = (("anti_windup", "none"),)
"""The controller state runs on through the clip: the behaviour of every run before the loop
options existed, and what the ODE models. Applied where the supply limit is ever reached."""

# A loop option the config does not have yet behaves as the value below (how the loop ran before
# the option existed); applying that value is then a no-op, any other value an error.
_IMPLICIT = {("anti_windup", "none"), ("current_limit_a", None)}


@dataclass(frozen=True)
class Row:
    scenario: str
    controller: str
    value: float | None
    expected: str
    sources: tuple[str, ...]
    options: tuple[tuple[str, object], ...] = ()
    margin: tuple[str, float] | None = None
    note: str = ""

    @property
    def id(self) -> str:
        opts = ",".join(f"{k}={v}" for k, v in self.options)
        value = "" if self.value is None else f"@{self.value:g}"
        return f"{self.scenario}/{self.controller}{value}" + (f"[{opts}]" if opts else "")


def _rows() -> list[Row]:
    rows: list[Row] = []
    # paper_initial_tilt: 1 deg, unlimited U, ideal sensor (Figs. 5, 6, 8, 9): the linear model's
    # own setting (no clip, so the anti-windup scheme does not act)
    for ctrl, outcome, note in (
        ("paper_r15", "balanced", "1.000 deg, 178 V"),
        ("paper_dpp5", "balanced", "1.000 deg, 178 V"),
        ("paper_dpp4", "balanced", "1.000 deg, 178 V"),
        ("paper_dpp3", "fell", "unstable loop (Fig. 6)"),
        ("paper_bt4", "fell", "the paper's R_rb (Fig. 8)"),
        ("paper_schur4", "fell", "the paper's R_rc (Fig. 8)"),
    ):
        rows.append(Row("paper_initial_tilt", ctrl, None, outcome, (LINEAR, ODE), note=note))
    # initial_tilt_15v: 1 deg with U clipped to 15 V (the linear loops ask ~185 V at t = 0).
    # With conditioning (the default) R15, DPP5, DPP4 balance (3.2-3.4 % saturated; capture
    # angle 1.83 deg); DPP3's loop is unstable and falls. Without anti-windup all four fall
    # (capture angle just below 1 deg: the ODE gives 0.958-0.966 deg).
    for ctrl in ("paper_r15", "paper_dpp5", "paper_dpp4"):
        rows.append(
            Row("initial_tilt_15v", ctrl, None, "balanced", (ODE, LINEAR_SATURATED),
                margin=("theta0_deg", 1.3), note="settles 0.74-1.08 s")
        )  # fmt: skip
        rows.append(
            Row("initial_tilt_15v", ctrl, None, "fell", (ODE,), NO_ANTI_WINDUP,
                margin=("theta0_deg", 0.97), note="88-89 % saturated until the fall")
        )  # fmt: skip
    rows.append(
        Row("initial_tilt_15v", "paper_dpp3", None, "fell", (ODE, LINEAR_SATURATED),
            margin=("theta0_deg", 0.5), note="unstable loop; falls even from 0.5 deg")
    )  # fmt: skip
    rows.append(
        Row("initial_tilt_15v", "paper_dpp3", None, "fell", (ODE,), NO_ANTI_WINDUP,
            note="98 % saturated")
    )  # fmt: skip
    # current_limit_20a / _10a: 0.5 deg, 15 V, the driver limited to 20 A / 10 A (capture angles
    # 0.634 and 0.313 deg with conditioning, measured by the loop branch)
    for ctrl in ("paper_r15", "paper_dpp5", "paper_dpp4"):
        rows.append(Row("current_limit_20a", ctrl, None, "balanced", (ODE,)))
        rows.append(Row("current_limit_10a", ctrl, None, "fell", (ODE,)))
    # push: 5 N for 0.1 s at 0.4 m, 15 V
    for ctrl, note in (("paper_r15", "2.26 deg"), ("paper_dpp5", "2.26 deg"),
                       ("paper_dpp4", "2.30 deg")):  # fmt: skip
        rows.append(Row("push", ctrl, None, "balanced", (ODE,), note=note))
    # side_wind: 2 N at 0.3 m from 1 s to 4 s, 15 V, 10 s (6.6 V, never saturated)
    for ctrl, note in (("paper_r15", "0.77 deg"), ("paper_dpp5", "0.77 deg"),
                       ("paper_dpp4", "0.78 deg")):  # fmt: skip
        rows.append(Row("side_wind", ctrl, None, "balanced", (ODE,), note=note))
    # load_change: 2 kg at 0.4 m, 0.02 m off-centre, on 1 s, off 4 s, 15 V, 10 s
    for ctrl, note in (("paper_r15", "0.66 deg, 6.2 V"), ("paper_dpp5", "0.66 deg, 6.3 V"),
                       ("paper_dpp4", "1.23 deg, reaches 15 V")):  # fmt: skip
        rows.append(Row("load_change", ctrl, None, "balanced", (ODE,), note=note))
    # sensor_noise: 0.5 deg, IMU at 0.05 m (noise, bias, complementary filter), seed 1, 15 V:
    # theta is held, but the gyro bias makes the tilt-only controller hold theta = tau b, which
    # takes a steady flywheel acceleration (B_ g tau b / I2 = 0.69 rad/s^2, ~510 s to the back-EMF
    # limit: tests/test_loop_limits.py derives it). The ODE uses the library's sensor model with
    # the same seed (a sensor, not physics).
    for ctrl in ("paper_r15", "paper_dpp5", "paper_dpp4"):
        rows.append(Row("sensor_noise", ctrl, None, "drifting", (ODE,)))
    # push_sweep: a push of F N for 0.1 s at 0.4 m, 15 V: with conditioning both hold up to 6 N
    # and fall from 8 N; without anti-windup they hold up to 4 N and fall from 6 N (the ODE gives
    # way at 5.03-5.06 N)
    for ctrl in ("paper_r15", "paper_dpp4"):
        for force in (0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 20.0, 40.0):
            rows.append(
                Row("push_sweep", ctrl, force, "balanced" if force < 7.0 else "fell",
                    (ODE, LINEAR_SATURATED), note="nothing happens" if force == 0.0 else "")
            )  # fmt: skip
        for force, outcome, factor in ((4.0, "balanced", 1.1), (6.0, "fell", 0.9)):
            rows.append(
                Row("push_sweep", ctrl, force, outcome, (ODE,), NO_ANTI_WINDUP,
                    margin=("push.0.force_n", factor))
            )  # fmt: skip
    return rows


ROWS = _rows()


def _config(row: Row) -> tuple[SimConfig, BikeParameters | None]:
    """The row's experiment (the scenario's config with the row's options) and bicycle."""
    sc = load_scenario(row.scenario)
    (variant,) = [v for v in sc.variants if v.sweep_value == row.value]
    return replace(variant.config, **dict(row.options)), sc.params


def _moved(config: SimConfig, key: str, factor: float) -> SimConfig:
    if key == "theta0_deg":
        return replace(config, theta0_deg=config.theta0_deg * factor)
    if key == "push.0.force_n":
        push = config.pushes[0]
        return replace(config, pushes=(replace(push, force_n=push.force_n * factor),))
    raise AssertionError(f"no margin rule for {key!r}")


# The wheels scenarios (model = "wheels"), measured on 2026-12-16 (mujoco 4.1.0) with
# `python bench/bench_wheels.py --scenarios`; figures in scenarios/README.md. Their test runs are
# slow (the wheels model costs about 3x the hinge per step): test_wheels_outcome is marked slow,
# tests/test_wheels_sim.py has the fast checks. Unlike ROWS these outcomes have NO independent
# source yet (neither the linear model nor the hinge ODE has contact, slip or lift-off): they are
# regression records of what the scenarios show, kept apart from ROWS for that reason.
EXPECTED_WHEELS: dict[tuple[str, str, float | None], str] = {
    # push at 0.05 m for 0.1 s on mu = 0.1: slides from 20 N, falls from 30 N
    ("wheels_low_friction_push", "paper_dpp4", 10.0): "balanced",  # 0.306 deg, no slip
    ("wheels_low_friction_push", "paper_dpp4", 20.0): "balanced",  # 0.646 deg, slides 2.6 mm
    ("wheels_low_friction_push", "paper_dpp4", 30.0): "fell",  # slides 8.6 mm, falls at 2.46 s
    ("wheels_low_friction_push", "paper_dpp4", 40.0): "fell",  # slides 17.8 mm, falls at 1.66 s
    # 0.02 s pushes at 0.5 m (fall limit 60 deg): the wheels lift from 300 N
    ("wheels_lift", "paper_dpp4", 200.0): "fell",
    ("wheels_lift", "paper_dpp4", 300.0): "fell",  # lift 27 mm
    ("wheels_lift", "paper_dpp4", 400.0): "fell",  # lift 47 mm
    ("wheels_lift", "paper_dpp4", 800.0): "fell",  # lift 65 mm
    # rolling at 1 m/s, push of 5 N for 0.1 s at 0.4 m
    ("wheels_rolling_push", "paper_r15", None): "balanced",  # 1.300 deg
    ("wheels_rolling_push", "paper_dpp5", None): "balanced",  # 1.300 deg
    ("wheels_rolling_push", "paper_dpp4", None): "balanced",  # 1.341 deg
    # initial tilts around the capture angle (10 mm crown: 1.860 deg, 20 mm: 1.919 deg)
    ("wheels_crown_10mm", "paper_dpp4", 1.8): "balanced",
    ("wheels_crown_10mm", "paper_dpp4", 1.85): "balanced",
    ("wheels_crown_10mm", "paper_dpp4", 1.9): "fell",
    ("wheels_crown_10mm", "paper_dpp4", 1.95): "fell",
    ("wheels_crown_10mm", "paper_dpp4", 2.0): "fell",
    ("wheels_crown_20mm", "paper_dpp4", 1.8): "balanced",
    ("wheels_crown_20mm", "paper_dpp4", 1.85): "balanced",
    ("wheels_crown_20mm", "paper_dpp4", 1.9): "balanced",
    ("wheels_crown_20mm", "paper_dpp4", 1.95): "fell",
    ("wheels_crown_20mm", "paper_dpp4", 2.0): "fell",
}


# The fault scenarios (scenarios/fault_*.toml), measured on 2026-12-18 (mujoco 4.1.0) with
# `sbtwb run scenarios/fault_X.toml --json`. Like EXPECTED_WHEELS these are regression records with
# no independent source (neither the linear model nor the hinge ODE has the faults); what each
# fault does physically (a 0 s dropout or a sag to the supply changes nothing bit for bit, the held
# reading, the sagging bound) is tested in tests/test_faults.py.
EXPECTED_FAULTS: dict[tuple[str, str, float | None], str] = {
    ("fault_encoder_glitch", "paper_dpp4", None): "drifting",  # as sensor_noise without it
    ("fault_encoder_glitch", "designed_lqg", None): "balanced",
    ("fault_encoder_stuck", "paper_dpp4", None): "drifting",  # as sensor_noise without it
    ("fault_encoder_stuck", "designed_lqg", None): "balanced",
    ("fault_gyro_spike", "paper_r15", None): "drifting",  # 0.995 deg; as sensor_noise
    ("fault_gyro_spike", "paper_dpp4", None): "drifting",  # 0.990 deg; as sensor_noise
    ("fault_gyro_spike", "designed_lqg", None): "balanced",
    ("fault_imu_dropout", "paper_r15", None): "drifting",  # as sensor_noise without it
    ("fault_imu_dropout", "paper_dpp4", None): "drifting",
    ("fault_imu_dropout", "designed_lqg", None): "balanced",
    # 0.1 s without a new reading: four times the loops' delay margin (about 25 ms)
    ("fault_missed_samples", "paper_r15", None): "fell",
    ("fault_missed_samples", "paper_dpp4", None): "fell",
    ("fault_missed_samples", "designed_lqg", None): "balanced",
    ("fault_supply_sag", "paper_r15", None): "fell",  # 7 V during the push
    ("fault_supply_sag", "paper_dpp4", None): "fell",
    ("fault_supply_sag", "designed_lqg", None): "balanced",  # 1.465 deg
}


# The riding scenarios (scenarios/ride_*.toml, model = "steer"): the acceptance asks that
# the steerable flywheel bicycle balances in every one (none drifting); measured so on 2026-12-18
# (mujoco 4.1.0). The turn's lean against atan(v^2 / (g R)) is tested in tests/test_ride.py.
EXPECTED_RIDE: dict[tuple[str, str, float | None], str] = {
    ("ride_handover", "paper_r15", None): "balanced",
    ("ride_handover", "paper_dpp5", None): "balanced",
    ("ride_handover", "paper_dpp4", None): "balanced",
    ("ride_push_3ms", "paper_r15", None): "balanced",
    ("ride_push_3ms", "paper_dpp5", None): "balanced",
    ("ride_push_3ms", "paper_dpp4", None): "balanced",
    ("ride_stop", "paper_r15", None): "balanced",
    ("ride_stop", "paper_dpp5", None): "balanced",
    ("ride_stop", "paper_dpp4", None): "balanced",
    ("ride_straight_1ms", "paper_r15", None): "balanced",
    ("ride_straight_1ms", "paper_dpp5", None): "balanced",
    ("ride_straight_1ms", "paper_dpp4", None): "balanced",
    ("ride_straight_3ms", "paper_r15", None): "balanced",
    ("ride_straight_3ms", "paper_dpp5", None): "balanced",
    ("ride_straight_3ms", "paper_dpp4", None): "balanced",
    ("ride_straight_5ms", "paper_r15", None): "balanced",
    ("ride_straight_5ms", "paper_dpp5", None): "balanced",
    ("ride_straight_5ms", "paper_dpp4", None): "balanced",
    ("ride_turn_5m_2ms", "paper_r15", None): "balanced",
    ("ride_turn_5m_2ms", "paper_dpp5", None): "balanced",
    ("ride_turn_5m_2ms", "paper_dpp4", None): "balanced",
    ("ride_turn_5m_2ms_steer", "paper_dpp4", None): "balanced",
}

#: The runs outside ROWS: regression records (wheels, faults) and the issue's riding requirement.
RECORDED: dict[tuple[str, str, float | None], str] = {
    **EXPECTED_WHEELS,
    **EXPECTED_FAULTS,
    **EXPECTED_RIDE,
}


def _shipped_runs() -> set[tuple[str, str, float | None]]:
    runs = set()
    for name in available():
        scenario = load_scenario(name)
        if scenario.excitation is not None:  # an identification experiment (docs/identify.md)
            continue
        for variant in scenario.variants:
            for ctrl in scenario.controllers:
                runs.add((name, ctrl, variant.sweep_value))
    return runs


def test_table_covers_every_shipped_run() -> None:
    keys = [(r.scenario, r.controller, r.value, r.options) for r in ROWS]
    assert len(keys) == len(set(keys)), "a run appears twice with the same options"
    hinge = {(r.scenario, r.controller, r.value) for r in ROWS}
    assert not hinge & set(RECORDED)
    assert hinge | set(RECORDED) == _shipped_runs()
    assert all(r.sources and set(r.sources) <= {LINEAR, ODE, LINEAR_SATURATED} for r in ROWS)


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r.id)
def test_outcome(row: Row) -> None:
    """MuJoCo gives the row's expected outcome."""
    config, params = _config(row)
    result = simulate(config, controllers.load(row.controller), name=row.controller, params=params)
    assert result.outcome == row.expected, (
        f"{row.id}: {result.outcome} "
        f"(max {result.max_abs_tilt_deg:.3f} deg, {result.saturated_fraction:.1%} saturated)"
    )
    if row.expected == "fell":
        assert result.fall_time_s is not None and result.max_abs_tilt_deg > config.fall_limit_deg
    if row.expected == "balanced":
        assert result.max_abs_tilt_deg < config.fall_limit_deg


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "controller", "value"), sorted(RECORDED, key=str))
def test_recorded_outcome(scenario: str, controller: str, value: float | None) -> None:
    """The wheels, fault and riding scenarios give their recorded outcomes (regression records,
    see above)."""
    sc = load_scenario(scenario)
    (variant,) = [v for v in sc.variants if v.sweep_value == value]
    result = simulate(
        variant.config, controllers.load(controller), name=controller, params=sc.params
    )
    assert result.outcome == RECORDED[(scenario, controller, value)], (
        f"{scenario}/{controller}/{value}: {result.outcome} "
        f"(max {result.max_abs_tilt_deg:.3f} deg, {result.saturated_fraction:.1%} saturated)"
    )


@pytest.mark.parametrize("row", [r for r in ROWS if LINEAR in r.sources], ids=lambda r: r.id)
def test_source_linear_verdict(row: Row) -> None:
    """Where the linear model applies, its verdict gives the expected outcome."""
    config, params = _config(row)
    assert params is None and config.loop.supply_v is None and config.loop.sensor.model == "ideal"
    assert not (config.pushes or config.winds or config.loads)
    v = verdict(linear_plant(), controllers.load(row.controller))
    assert v.stable is not None, f"{row.id}: the linear loop is marginal"
    assert ("balanced" if v.stable else "fell") == row.expected


def _ode_rows(fast: bool) -> list[Row]:
    """The rows with the ODE source: the fast set is every row with a margin (the boundaries)
    and the first row of each scenario; the others run with ``-m slow``."""
    rows = [r for r in ROWS if ODE in r.sources]
    seen: set[str] = set()
    chosen = []
    for r in rows:
        if r.margin is not None or r.scenario not in seen:
            chosen.append(r)
        seen.add(r.scenario)
    return chosen if fast else [r for r in rows if r not in chosen]


@pytest.mark.parametrize("row", _ode_rows(fast=True), ids=lambda r: r.id)
def test_source_independent_ode(row: Row) -> None:
    """The Lagrange ODE in the same loop gives the expected outcome (and keeps it over the
    row's margin)."""
    _check_ode(row)


@pytest.mark.slow
@pytest.mark.parametrize("row", _ode_rows(fast=False), ids=lambda r: r.id)
def test_source_independent_ode_all_rows(row: Row) -> None:
    """The same for the other rows (``-m slow``)."""
    _check_ode(row)


def _check_ode(row: Row) -> None:
    config, params = _config(row)
    R = controllers.load(row.controller)
    run = simulate_ode(config, R, params)
    assert run.outcome == row.expected, f"{row.id}: ODE {run.outcome}, {run.max_abs_tilt_deg} deg"
    if row.margin is not None:
        key, factor = row.margin
        moved = simulate_ode(_moved(config, key, factor), R, params)
        assert moved.outcome == row.expected, f"{row.id}: ODE {moved.outcome} at {key} x {factor}"


def test_ode_linearises_to_eq5() -> None:
    """The ODE's Jacobian at the upright is the paper's eq. (5) (plant_matrices)."""
    p = BikeParameters()
    A, B, _, _ = plant_matrices(p)
    x0, h = np.zeros(3), 1e-6
    J = np.empty((3, 3))
    for i in range(3):
        dx = np.zeros(3)
        dx[i] = h
        J[:, i] = (np.array(rhs(x0 + dx, 0.0, 0.0, (0.0, 0.0), [], p))
                   - np.array(rhs(x0 - dx, 0.0, 0.0, (0.0, 0.0), [], p))) / (2 * h)  # fmt: skip
    b = np.array(rhs(x0, h, 0.0, (0.0, 0.0), [], p)) - np.array(rhs(x0, -h, 0.0, (0.0, 0.0), [], p))
    np.testing.assert_allclose(J, A, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(b / (2 * h), B[:, 0], rtol=1e-7)


def test_ode_rk4_agrees_with_solve_ivp() -> None:
    """RK4 at the physics step against scipy's DOP853 (rtol 1e-11) on one saturating second."""
    from scipy.integrate import solve_ivp

    def dop853(x, h, args):
        sol = solve_ivp(lambda t, y: rhs(y, *args), (0.0, h), x, method="DOP853",
                        rtol=1e-11, atol=1e-14)  # fmt: skip
        return list(sol.y[:, -1])

    config = replace(load_scenario("initial_tilt_15v").config, duration_s=0.5, theta0_deg=0.9)
    R = controllers.load("paper_dpp4")
    a = simulate_ode(config, R)
    b = simulate_ode(config, R, integrator=dop853)
    assert np.max(np.abs(a.tilt_rad - b.tilt_rad)) < 1e-9 * math.radians(1.0)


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


@pytest.mark.parametrize(
    "row", [r for r in ROWS if LINEAR_SATURATED in r.sources], ids=lambda r: r.id
)
def test_source_linear_saturated_model(row: Row) -> None:
    """The 15 V rows with conditioning: the linear model with the same saturation agrees."""
    cfg, params = _config(row)
    assert (
        cfg.loop.anti_windup == "conditioning" and cfg.loop.supply_v is not None and params is None
    )
    push = None
    if cfg.pushes:
        (p,) = cfg.pushes
        push = (p.time_s, p.force_n, p.duration_s, p.height_m)
    R = controllers.load(row.controller)
    assert _linear_saturated_outcome(R, cfg.theta0_deg, cfg.loop.supply_v, push) == row.expected
