"""sbtwb_sim.design: the physical bounds, the spec format, the syntheses and the shipped files.

Expected values and their sources: the bounds of issue 9 (static 5.976 deg, linear 5.785 deg,
nonlinear full-voltage-held 5.795 deg, 20 A torque bound 2.12 deg), an independent ODE solve
(scipy's solve_ivp on the nonlinear equations written out here), and LQR theory.
"""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.integrate

from sbtwb_sim import controllers
from sbtwb_sim.design import (
    current_limit_bound_deg,
    design,
    linear_capture_bound_deg,
    load_spec,
    static_bound_deg,
    unstable_mode,
    write_controllers,
)
from sbtwb_sim.design.evaluate import is_stable, payload_parameters, robust_cases
from sbtwb_sim.design.lqg import candidates, lqg_controller, lqr_gain
from sbtwb_sim.design.spec import LqgWeights, parse_spec
from sbtwb_sim.errors import InputError
from sbtwb_sim.plant import BikeParameters, plant_matrices

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = ROOT / "designs"
CONTROLLERS = ROOT / "controllers"


def _full_voltage_returns(theta0_deg: float, supply_v: float = 15.0) -> bool:
    """Nonlinear bicycle from rest at theta0, +supply held: does theta reach 0 (independent)?

    J theta'' = B_ g sin(theta) - tau, I2 (theta'' + phi'') = tau,
    tau = a Km (U - a Ke phi') / R, J = A_ - I2 (the hinge model's exact equations).
    """
    p = BikeParameters()
    J = p.m1 * p.h1**2 + p.m2 * p.h2**2 + p.I1
    Bg = (p.m1 * p.h1 + p.m2 * p.h2) * p.g

    def f(_t: float, x: np.ndarray) -> list[float]:
        th, thd, phd = x
        tau = p.a * p.Km * (supply_v - p.a * p.Ke * phd) / p.R
        thdd = (Bg * math.sin(th) - tau) / J
        return [thd, thdd, tau / p.I2 - thdd]

    def upright(_t: float, x: np.ndarray) -> float:
        return x[0]

    def turned(_t: float, x: np.ndarray) -> float:
        return x[1]

    upright.terminal = True  # type: ignore[attr-defined]
    turned.terminal = True  # type: ignore[attr-defined]
    turned.direction = 1.0  # type: ignore[attr-defined]
    sol = scipy.integrate.solve_ivp(
        f,
        (0.0, 20.0),
        [math.radians(theta0_deg), 0.0, 0.0],
        rtol=1e-11,
        atol=1e-13,
        events=[upright, turned],
        first_step=1e-6,
    )
    return sol.t_events[0].size > 0


def _nonlinear_bound_deg() -> float:
    lo, hi = 5.0, 6.0
    assert _full_voltage_returns(lo) and not _full_voltage_returns(hi)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if _full_voltage_returns(mid):
            lo = mid
        else:
            hi = mid
    return lo


def test_static_and_current_bounds_match_issue_figures() -> None:
    # issue 9: asin(tau_stall / (B g)) = 5.976 deg; asin(Km 20 / (B g)) = 2.12 deg
    assert static_bound_deg() == pytest.approx(5.976, abs=5e-4)
    assert current_limit_bound_deg(current_a=20.0) == pytest.approx(2.124, abs=5e-4)


def test_linear_bound_matches_issue_and_independent_nonlinear_solve() -> None:
    linear = linear_capture_bound_deg()
    nonlinear = _nonlinear_bound_deg()
    # issue 9: 5.785 deg linear (left eigenvector), 5.795 deg nonlinear with full voltage held
    assert linear == pytest.approx(5.785, abs=5e-4)
    assert nonlinear == pytest.approx(5.795, abs=2e-3)
    # sin(theta) < theta weakens gravity: the nonlinear plant allows slightly more
    assert linear < nonlinear < linear + 0.03
    assert nonlinear < static_bound_deg()


def test_unstable_mode_left_eigenvector() -> None:
    A, _, _, _ = plant_matrices(BikeParameters())
    lam, w = unstable_mode()
    np.testing.assert_allclose(w @ A, lam * w, rtol=1e-10, atol=1e-12)
    # the pendulum pole sqrt(B g / J) to first order (back-EMF coupling is weak)
    assert lam == pytest.approx(math.sqrt(A[1, 0]), rel=2e-3)


def test_bound_scales_with_supply() -> None:
    assert linear_capture_bound_deg(supply_v=7.5) == pytest.approx(
        linear_capture_bound_deg() / 2, rel=1e-12
    )
    with pytest.raises(InputError):
        linear_capture_bound_deg(supply_v=-1.0)


def test_lqr_with_large_mode_weight_feeds_back_the_mode_coordinate() -> None:
    # theory: as q_z grows the LQR gain aligns with w (the cheap control of the unstable mode)
    p = BikeParameters()
    _, w = unstable_mode(p)
    K = lqr_gain(p, LqgWeights(), 1e10, 1e-2).ravel()
    cos = abs(K @ w) / (np.linalg.norm(K) * np.linalg.norm(w))
    assert cos > 0.999


def test_static_controller_from_all_three_states() -> None:
    p = BikeParameters()
    K = lqr_gain(p, LqgWeights(), 1e6, 1.0)
    c = lqg_controller(p, K, ("wheel_speed", "tilt", "tilt_rate"), LqgWeights())
    assert c.nstates == 0
    assert list(c.input_labels) == ["wheel_speed", "tilt", "tilt_rate"]
    np.testing.assert_allclose(np.asarray(c.D).ravel(), -K.ravel()[[2, 0, 1]])
    A, B, _, _ = plant_matrices(p)
    ev = np.linalg.eigvals(A - B @ K)
    assert np.all(ev.real < 0)
    assert is_stable(p, c)


def test_estimator_controller_when_a_state_is_not_measured() -> None:
    p = BikeParameters()
    K = lqr_gain(p, LqgWeights(), 1e6, 1.0)
    c = lqg_controller(p, K, ("tilt",), LqgWeights())
    assert c.nstates == 3 and list(c.input_labels) == ["tilt"]
    # separation principle: closed-loop poles = eig(A - B K) and eig(A - L C)
    from sbtwb_sim.design.evaluate import closed_loop_poles

    ev = closed_loop_poles(p, c)
    A, B, _, _ = plant_matrices(p)
    for pole in np.linalg.eigvals(A - B @ K):
        assert np.min(np.abs(ev - pole)) < 1e-6 * max(1.0, abs(pole))
    assert is_stable(p, c)


def test_payload_parameters_combine_masses() -> None:
    p = BikeParameters()
    q = payload_parameters(p, 5.0, 0.3)
    assert q.m1 * q.h1 == pytest.approx(p.m1 * p.h1 + 1.5)
    # inertia about the contact line is additive: I1 + m1 h1^2 (+ m h^2)
    assert q.I1 + q.m1 * q.h1**2 == pytest.approx(p.I1 + p.m1 * p.h1**2 + 5 * 0.09)


def test_robust_cases_are_eight_corners_and_a_payload() -> None:
    spec = load_spec(DESIGNS / "lqg_15v.toml")
    cases = robust_cases(spec)
    assert len(cases) == 9 and sum(c.payload for c in cases) == 1
    m1s = sorted({round(c.params.m1, 6) for c in cases if not c.payload})
    assert m1s == [round(10.024 * 0.7, 6), round(10.024 * 1.3, 6)]


# ---- spec errors: one line naming the file, the key and the value


def _spec_error(tmp_path: Path, text: str) -> str:
    f = tmp_path / "bad.toml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as exc:
        load_spec(f)
    line = exc.value.one_line()
    assert "\n" not in line and str(f) in line
    return line


@pytest.mark.parametrize(
    ("text", "key", "value"),
    [
        ('method = "pid"', "method", "'pid'"),
        ('method = "lqg"\nbogus = 1', "bogus", "1"),
        ('method = "lqg"\n[actuator]\nsupply_v = -15', "actuator.supply_v", "-15"),
        ('method = "lqg"\n[sensors]\ninputs = ["tilt_rate"]', "sensors.inputs", "tilt_rate"),
        ('method = "lqg"\n[lqg]\nmode_weight = []', "lqg.mode_weight", "[]"),
        ('method = "lqg"\n[plant]\nm9 = 1.0', "plant.m9", "1.0"),
        ('method = "lqg"\n[plant]\nm1 = -1.0', "plant.m1", "-1.0"),
        (
            'method = "lqg"\n[targets]\ncapture_current_limit_deg = 2.0',
            "targets.capture_current_limit_deg",
            "2.0",
        ),
        ('method = "hinf"\n[hinf]\neffort = {num=[1.0], den=[1.0]}', "hinf.sensitivity", None),
        (
            'method = "hinf"\n[hinf]\nsensitivity = {num=[1.0,2,3,4], den=[1.0]}\n'
            "effort = {num=[1.0], den=[1.0]}",
            "hinf.sensitivity.num",
            "4",
        ),
        (
            'method = "hinf"\n[hinf]\nsensitivity = {num=[1.0], den=[1.0]}\n'
            "effort = {num=[1.0], den=[1.0]}\ngamma_factor = 0.5",
            "hinf.gamma_factor",
            "0.5",
        ),
        (
            'method = "hinf"\n[hinf]\nsensitivity = {num=[1.0], den=[1.0]}\n'
            'effort = {num=[1.0], den=[1.0]}\nreductions = ["magic"]',
            "hinf.reductions",
            "magic",
        ),
        ('method = "lqg"\n[robustness]\nm1 = 1.5', "robustness.m1", "1.5"),
        ('method = "lqg"\n[hinf]\ngamma_factor = 1.0', "hinf", None),
    ],
)
def test_bad_spec_names_file_key_value(tmp_path: Path, text: str, key: str, value: str) -> None:
    line = _spec_error(tmp_path, text)
    assert key in line
    if value is not None:
        assert value in line


def test_bad_spec_not_toml_and_missing(tmp_path: Path) -> None:
    assert "not valid TOML" in _spec_error(tmp_path, "method = ")
    with pytest.raises(InputError, match="no such design file"):
        load_spec(tmp_path / "missing.toml")


def test_cli_bad_spec_exit_2_one_line_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sbtwb_sim.cli import main

    f = tmp_path / "bad.toml"
    f.write_text('method = "lqg"\n[loop]\nanti_windup = "magic"\n', encoding="utf-8")
    out = tmp_path / "c.toml"
    assert main(["design", str(f), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "loop.anti_windup" in lines[0] and "'magic'" in lines[0]
    assert str(f) in lines[0]
    assert not out.exists()


def test_parse_defaults() -> None:
    spec = parse_spec({"method": "lqg"})
    assert spec.inputs == ("tilt", "tilt_rate", "wheel_speed")
    assert spec.params == BikeParameters() and spec.supply_v == 15.0
    assert candidates(spec.lqg)[0] == (1e4, 1e-2)  # type: ignore[arg-type]


# ---- the shipped H-infinity design: regenerated, compared within round-off


def _matrices(sys: control.StateSpace) -> list[np.ndarray]:
    return [np.atleast_2d(np.asarray(getattr(sys, k), dtype=float)) for k in "ABCD"]


@pytest.fixture(scope="module")
def hinf_result():
    """One run of the shipped H-infinity design (synthesis, reductions, margins)."""
    return design(load_spec(DESIGNS / "hinf_15v.toml"))


def test_shipped_hinf_files_are_what_design_writes(tmp_path: Path, hinf_result) -> None:
    result = hinf_result
    paths = write_controllers(result, tmp_path / "designed_hinf.toml")
    assert [p.name for p in paths] == [
        "designed_hinf.toml",
        "designed_hinf_dpp.toml",
        "designed_hinf_balanced.toml",
    ]
    for p in paths:
        new = controllers.load_spec(p)
        old = controllers.load_spec(CONTROLLERS / p.name)
        assert new.inputs == old.inputs == ("tilt_error",)
        for a, b in zip(_matrices(new.system), _matrices(old.system), strict=True):
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(b).max()))


def test_written_controllers_take_the_spec_name_not_the_file_name(tmp_path: Path, hinf_result):
    paths = write_controllers(hinf_result, tmp_path / "mine.toml")
    assert [p.name for p in paths] == ["mine.toml", "mine_dpp.toml", "mine_balanced.toml"]
    # designs/README.md: the spec's `name` (hinf_15v.toml says "designed_hinf"), NAME_METHOD for
    # a reduction
    names = [controllers.load_spec(p).name for p in paths]
    assert names == ["designed_hinf", "designed_hinf_dpp", "designed_hinf_balanced"]


def test_hinf_checks_every_controller_against_the_capture_target(hinf_result) -> None:
    # hinf_15v.toml: targets.capture_deg = 4.5 (issue 9's target for the theta-only design) and
    # capture_current_limit_deg = 2.0 with the 20 A driver (94 % of the 2.124 deg torque bound)
    targets = hinf_result.report["targets"]
    assert set(targets) == {"designed_hinf", "designed_hinf_dpp", "designed_hinf_balanced"}
    for checks in targets.values():
        assert checks == {
            "capture_deg": {"target_deg": 4.5, "outcome": "balanced", "met": True},
            "capture_current_limit_deg": {"target_deg": 2.0, "outcome": "balanced", "met": True},
        }


def test_hinf_warns_in_one_line_about_a_capture_target_it_misses(tmp_path, monkeypatch, capsys):
    """A target above the physical 15 V bound (5.795 deg, issue 9) cannot be met by any
    controller: the command says so in one line naming the key, and still writes."""
    import sbtwb_sim.design as design_mod
    from sbtwb_sim.cli import main
    from sbtwb_sim.design.hinf import HinfResult

    shipped = controllers.load("designed_hinf")
    monkeypatch.setattr(  # the synthesis itself is tested above; here only the targets
        design_mod, "hinf_design", lambda params, weights, name: HinfResult(shipped, 1.0, 1.2)
    )
    text = (DESIGNS / "hinf_15v.toml").read_text(encoding="utf-8")
    spec = tmp_path / "far.toml"
    spec.write_text(text.replace("capture_deg = 4.5", "capture_deg = 8.0"), encoding="utf-8")
    out = tmp_path / "far_out.toml"
    assert main(["design", str(spec), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1
    assert f"{spec}: targets.capture_deg = 8: not met by designed_hinf" in warnings[0]
    assert out.is_file()


def test_hinf_design_linear_properties(hinf_result) -> None:
    spec = hinf_result.spec
    rep = hinf_result.report
    h = rep["hinf"]
    assert h["gamma"] == pytest.approx(spec.hinf.gamma_factor * h["gamma_optimal"])  # type: ignore[union-attr]
    dpp = rep["controllers"]["designed_hinf_dpp"]
    assert dpp["order"] <= 5
    for name, info in rep["controllers"].items():
        assert info["stable"], name
        assert all(info["robust_linear"].values()), (name, info["robust_linear"])
        assert info["margins"]["gain_lower_db"] < 0 < info["margins"]["gain_upper_db"]


# ---- the shipped LQG: its gain is the LQR gain of one grid point (the search's winner)


def test_shipped_lqg_is_an_lqr_gain_of_the_grid() -> None:
    """The shipped gain is the LQR gain of exactly one grid point, judged by the optimality
    condition itself instead of a second Riccati solve: for the gain K, the Lyapunov equation
    (A - B K)^T P + P (A - B K) + Q + K^T R K = 0 gives the cost matrix P of that gain (scipy's
    Lyapunov solver, no Riccati solver involved), and K is optimal for (Q, R) exactly when
    K = R^-1 B^T P. The weight q_z = 1e6 makes the Riccati solution ill-conditioned, so a gain
    recomputed by another LAPACK build differs from the shipped one by a few 1e-9 relative; the
    optimality residual of the right grid point is of that size, the other grid points' are of
    order one."""
    import scipy.linalg

    from sbtwb_sim.design.bounds import unstable_mode

    spec = load_spec(DESIGNS / "lqg_15v.toml")
    shipped = controllers.load_spec("designed_lqg")
    assert shipped.inputs == spec.inputs == ("tilt", "tilt_rate", "wheel_speed")
    K = -np.asarray(shipped.system.D, dtype=float).reshape(1, 3)  # U = -K x, every state measured
    A, B, _, _ = plant_matrices(spec.params)
    _, w = unstable_mode(spec.params)
    weights = spec.lqg
    R = np.array([[weights.control_weight]])  # type: ignore[union-attr]
    residuals = {}
    for qz, qw in candidates(weights):  # type: ignore[arg-type]
        Q = qz * np.outer(w, w) + np.diag([weights.tilt_weight, weights.tilt_rate_weight, qw])  # type: ignore[union-attr]
        P = scipy.linalg.solve_continuous_lyapunov((A - B @ K).T, -(Q + K.T @ R @ K))
        optimal = np.linalg.solve(R, B.T @ P)
        residuals[(qz, qw)] = float(np.max(np.abs(optimal - K) / np.abs(K)))
    matches = [point for point, r in residuals.items() if r < 1e-7]
    assert len(matches) == 1, residuals
    others = [r for point, r in residuals.items() if point not in matches]
    assert min(others) > 1e-2, residuals
    qz, qw = matches[0]
    assert f"q_z = {qz:g}" in shipped.description and f"q_w = {qw:g}" in shipped.description
    # and the project's own design path gives that gain within the Riccati solve's round-off
    c = lqg_controller(spec.params, lqr_gain(spec.params, weights, qz, qw), spec.inputs, weights)  # type: ignore[arg-type]
    np.testing.assert_allclose(np.asarray(c.D).ravel(), -K.ravel(), rtol=1e-7)


def test_static_gain_file_round_trip(tmp_path: Path) -> None:
    # an order-0 multi-input controller (the lqg design) is written with empty A, B, C
    sys0 = control.ss([], [], [], [[1.5, -2.0, 0.25]], inputs=["tilt", "tilt_rate", "wheel_speed"])
    path = controllers.save(sys0, tmp_path / "k.toml", inputs=["tilt", "tilt_rate", "wheel_speed"])
    back = controllers.load_spec(path)
    assert back.order == 0 and back.inputs == ("tilt", "tilt_rate", "wheel_speed")
    np.testing.assert_array_equal(np.asarray(back.system.D), [[1.5, -2.0, 0.25]])


@pytest.mark.slow
def test_shipped_lqg_is_what_design_writes(tmp_path: Path) -> None:
    # the whole bounded search (about 2 minutes on an idle 2-core machine): same winner, same file.
    # The winner's gain is an LQR gain at q_z = 1e6, whose Riccati solution another LAPACK build
    # reproduces to a few 1e-9 only; that it is the optimal gain of that grid point is checked
    # without a Riccati solver in test_shipped_lqg_is_an_lqr_gain_of_the_grid. Here: the same
    # grid point wins, and the written gain is that gain within the Riccati solve's round-off.
    # Three grid points tie at the capture bound; the tie-break (design/lqg.py, docs/design.md)
    # picks this one, so this checks the tie-break on the real grid too.
    result = design(load_spec(DESIGNS / "lqg_15v.toml"))
    assert not result.report["search"]["cut_by_time"]
    (path,) = write_controllers(result, tmp_path / "designed_lqg.toml")
    new = controllers.load_spec(path)
    old = controllers.load_spec("designed_lqg")
    assert new.inputs == old.inputs
    for weight in ("q_z", "q_w"):
        name = f"{weight} = "
        assert (
            new.description.split(name)[1].split(" ")[0]
            == old.description.split(name)[1].split(" ")[0]
        )
    np.testing.assert_allclose(np.asarray(new.system.D), np.asarray(old.system.D), rtol=1e-7)
