"""MuJoCo against the discrete-time linear loop (NRMS <= 1e-5) and the continuous model (reported),
the capture-angle search, ``sbtwb validate``."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.capture import capture_angle
from sbtwb_sim.cli import main
from sbtwb_sim.validation import linear as validation


def test_nrms_definition() -> None:
    lin = np.array([1.0, -0.5, 0.25, 0.0])
    assert validation.normalized_rms_error(lin, lin) == 0.0
    sim = lin + np.array([0.0, 0.02, -0.02, 0.0])
    assert validation.normalized_rms_error(sim, lin) == pytest.approx(math.sqrt(0.0002), rel=1e-12)
    # a shorter run (the bike fell) is compared over its own samples
    assert validation.normalized_rms_error(sim[:2], lin) == pytest.approx(
        math.sqrt(0.0002), rel=1e-12
    )
    assert validation.normalized_rms_error(np.array([np.nan, 0.0]), lin[:2]) == math.inf


@pytest.mark.parametrize("name", validation.VALIDATION_CONTROLLERS)
def test_mujoco_reproduces_the_discrete_linear_loop(name: str) -> None:
    """MuJoCo against the discrete loop it implements: within 1e-5 NRMS (the check).

    The continuous model's figure is reported, held to the former 1 % only as a sanity bound.
    """
    system = validation.validation_controller(name)
    cmp = validation.compare(name, system, config=validation.paper_config(None))
    assert cmp.outcome == "balanced"
    assert cmp.linear_stable
    assert cmp.window_s == pytest.approx(5.0)
    assert cmp.linear_peak_tilt_deg == pytest.approx(1.0, rel=1e-12)  # the start is the peak
    assert cmp.passes, f"{name}: NRMS vs discrete loop {cmp.nrms_discrete:.3g}"
    assert cmp.nrms_discrete <= validation.DISCRETE_NRMS_TARGET
    # not trivially zero: MuJoCo's nonlinear bike and its integrator against a linear recursion
    assert cmp.nrms_discrete > 0.0
    assert cmp.within_continuous_reference
    assert cmp.nrms_continuous > 10 * cmp.nrms_discrete  # discretisation dominates that figure


def _faulty(*, extra_delay: bool = False, i1_factor: float = 1.0):
    """simulate() with a fault in the MuJoCo run only (the linear references stay nominal)."""
    from sbtwb_sim.loop import simulate
    from sbtwb_sim.plant import BikeParameters

    def run(config, controller, *, name, params=None):
        p = params or BikeParameters()
        if extra_delay:
            config = replace(config, delay_samples=config.loop.delay_samples + 1)
        return simulate(config, controller, name=name, params=replace(p, I1=i1_factor * p.I1))

    return run


@pytest.mark.parametrize(
    "fault", [{"extra_delay": True}, {"i1_factor": 1.1}], ids=["one_extra_sample", "I1_plus_10pct"]
)
def test_the_check_detects_a_fault_the_1_percent_band_misses(fault) -> None:
    """One extra sample of delay, or I1 +10 % in MuJoCo only: the discrete check fails.

    Both stay inside the former 1 % band against the continuous model (the issue measured
    0.62-0.68 % and 0.58-0.72 %), which is why that band is no longer the check.
    """
    name = "paper_dpp4"
    system = validation.validation_controller(name)
    cmp = validation.compare(
        name, system, config=validation.paper_config(None), simulate=_faulty(**fault)
    )
    assert cmp.outcome == "balanced"  # the fault does not make the bike fall
    assert not cmp.passes
    assert cmp.nrms_discrete > 100 * validation.DISCRETE_NRMS_TARGET
    assert cmp.within_continuous_reference  # the old check would have passed it


def test_discrete_loop_is_the_zoh_plant_under_the_tustin_controller() -> None:
    """Independent check of the reference: python-control's discrete feedback loop.

    ``c2d(P, T, "zoh")`` with ``c2d(R, T, "tustin")`` in its negative feedback path (u = -R theta,
    the loop with w = 0), released from the plant state of a 1 deg tilt
    (``control.initial_response``), must give the same samples of theta.
    """
    import control

    from sbtwb_sim.analysis.response import initial_state
    from sbtwb_sim.plant import linear_plant

    plant = linear_plant()
    R = validation.validation_controller("paper_dpp4")
    cfg = replace(validation.paper_config(None), duration_s=0.5)
    t, tilt, _ = validation.discrete_loop_response(plant, R, cfg)
    T = 1.0 / cfg.loop.loop_rate_hz
    plant_d = control.c2d(plant, T, "zoh")
    controller_d = control.c2d(R, T, "tustin")
    loop = control.feedback(plant_d, controller_d, sign=-1)  # states [plant; controller]
    assert np.array_equal(np.asarray(loop.A)[3:, 3:], np.asarray(controller_d.A))
    x0 = np.concatenate([initial_state(plant, math.radians(1.0)), np.zeros(R.nstates)])
    ref = control.initial_response(loop, T=t, X0=x0)
    np.testing.assert_allclose(tilt, np.ravel(ref.outputs), rtol=0, atol=1e-12)
    assert t.size == 501 and tilt[0] == pytest.approx(math.radians(1.0), rel=1e-15)


def test_discrete_loop_with_one_sample_of_delay_lags_by_one_sample() -> None:
    """With delay_samples = 1 the applied voltage is the nominal loop's command one sample late
    at k = 1 (both loops see the same theta_0 and theta_1, which the voltage at k = 0 does not
    change: it is 0 in the delayed loop and held by the ZOH in the other)."""
    from sbtwb_sim.plant import linear_plant

    plant = linear_plant()
    R = validation.validation_controller("paper_dpp4")
    cfg = replace(validation.paper_config(None), duration_s=0.01, settle_hold_s=0.005)
    _, tilt0, v0 = validation.discrete_loop_response(plant, R, cfg)
    _, tilt1, v1 = validation.discrete_loop_response(plant, R, replace(cfg, delay_samples=1))
    assert v1[0] == 0.0 and v0[0] != 0.0
    assert tilt1[0] == tilt0[0]
    assert v1[1] == pytest.approx(v0[0], rel=1e-12)  # e_0 is the same in both


def test_the_15v_supply_breaks_the_linear_prediction() -> None:
    """At 15 V U saturates at t = 0 (the linear loop asks for more): both references are off."""
    system = validation.validation_controller("paper_dpp4")
    cmp = validation.compare("paper_dpp4", system, config=validation.paper_config(15.0))
    assert cmp.sim_peak_voltage_v <= 15.0 + 1e-12
    assert cmp.saturated_fraction > 0.0
    assert cmp.linear_peak_voltage_v > 15.0  # the linear loop asks far more than the supply
    assert cmp.nrms_continuous > validation.CONTINUOUS_NRMS_REFERENCE
    assert not cmp.passes


def test_project_bt4_is_a_4th_order_balanced_truncation() -> None:
    """project_bt4 is reduce(paper_r15, 4, "balanced"): 4 states, the unstable and near-origin
    poles of paper_r15 kept, and the stable part within the balanced-truncation error bound
    (twice the sum of the discarded Hankel singular values of the stable part)."""
    import scipy.linalg

    from sbtwb_sim import controllers
    from sbtwb_sim.reduction import decompose

    full = controllers.load("paper_r15")
    system = validation.validation_controller(validation.PROJECT_BT4)
    assert system.nstates == 4
    full_poles = np.linalg.eigvals(np.asarray(full.A))
    kept = full_poles[full_poles.real > -1e-6 * np.max(np.abs(full_poles))]
    poles = np.linalg.eigvals(np.asarray(system.A))
    for p in kept:  # the unstable pole near +10.3 and the near-origin pair
        assert np.min(np.abs(poles - p)) <= 1e-6 * max(1.0, abs(p))
    # the stable part's Hankel singular values, from its two Gramians (scipy, independent of
    # the reduction code): the H-infinity error of the stable part is at most 2 * sum of the
    # discarded ones, checked on a frequency grid
    stable = decompose(full).stable
    A, B, C = (np.asarray(m, dtype=float) for m in (stable.A, stable.B, stable.C))
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    hsv = np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wo))))[::-1]
    n_kept_stable = 4 - kept.size
    bound = 2.0 * float(np.sum(hsv[n_kept_stable:]))
    w = np.logspace(-1, 4, 300)
    err = max(abs(complex(full(1j * x)) - complex(system(1j * x))) for x in w)
    assert err <= bound * (1 + 1e-6)


@dataclass
class _Fake:
    outcome: str


def _threshold_sim(boundary: float, calls: list[float], holes: tuple[float, float] | None = None):
    """A stand-in for simulate(): balanced below ``boundary`` (except inside ``holes``)."""

    def sim(config, controller, *, name, params=None):
        calls.append(config.theta0_deg)
        ok = config.theta0_deg < boundary
        if holes is not None and holes[0] < config.theta0_deg < holes[1]:
            ok = False
        return _Fake("balanced" if ok else "fell")

    return sim


def test_bisection_brackets_the_boundary_to_the_resolution() -> None:
    calls: list[float] = []
    res = capture_angle(None, name="x", simulate=_threshold_sim(3.21, calls))
    assert res.capture_angle_deg < 3.21 <= res.first_failure_deg
    assert res.first_failure_deg - res.capture_angle_deg <= 0.05
    assert not res.top_captured and res.monotonic and res.violations == []
    assert len(calls) == len(res.trials) == len(set(calls))  # no start simulated twice
    assert calls[0] == pytest.approx(29.95)  # the bracket top first


def test_bisection_reports_a_captured_top_and_a_controller_that_captures_nothing() -> None:
    top = capture_angle(None, name="x", simulate=_threshold_sim(100.0, []))
    assert top.top_captured and top.capture_angle_deg == pytest.approx(29.95)
    none = capture_angle(None, name="x", simulate=_threshold_sim(0.01, []))
    assert none.capture_angle_deg == 0.0 and none.first_failure_deg == 0.05


def test_monotonicity_check_finds_a_hole() -> None:
    res = capture_angle(None, name="x", simulate=_threshold_sim(10.0, [], holes=(1.5, 2.5)))
    # bisection sees 29.95, 0.05, 15, 7.5, 3.8 (captured) ... ; the check below finds the hole
    assert not res.monotonic
    assert any("below the capture angle" in v for v in res.violations)


def test_capture_cli_on_the_real_model(capsys) -> None:
    assert main(["capture", "paper_dpp4", "--json"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert {"controller", "supply_v", "capture_angle_deg"} <= set(data)
    assert data["controller"] == "paper_dpp4" and data["supply_v"] == 15.0
    angle, failure = data["capture_angle_deg"], data["first_failure_deg"]
    assert 0.0 < angle < failure <= angle + 0.05
    outcomes = dict((round(a, 9), o) for a, o in data["trials"])
    assert outcomes[round(angle, 9)] == "balanced" and outcomes[round(failure, 9)] != "balanced"
    assert data["monotonic"] is True
    assert "theta0 =" in captured.err  # progress on stderr


def test_capture_cli_bad_input(capsys) -> None:
    assert main(["capture", "paper_dpp4", "--supply", "-3"]) == 2
    assert "--supply = '-3'" in capsys.readouterr().err
    assert main(["capture", "no_such_controller"]) == 2
    assert "no_such_controller" in capsys.readouterr().err


@pytest.fixture
def one_table_row(monkeypatch) -> None:
    """The every-controller table of ``validate`` cut to one row: its captures are real searches
    (tested in tests/test_design_table.py), which the report tests here need not repeat."""
    from sbtwb_sim.design import table

    monkeypatch.setattr(table, "row_names", lambda: [("paper (printed)", "paper_dpp4")])


def test_validate_cli_writes_the_report(tmp_path: Path, monkeypatch, one_table_row) -> None:
    """The whole report; the capture searches (tested above on the real model) are stubbed."""
    searched = []

    def quick_capture(name, supply_v, anti_windup="conditioning", current_limit_a=None):
        searched.append((name, supply_v))
        return capture_angle(None, name=name, supply_v=supply_v, simulate=_threshold_sim(1.0, []))

    monkeypatch.setattr(validation, "capture_at", quick_capture)
    out = tmp_path / "val"
    assert main(["validate", "--out", str(out), "--jobs", "1"]) == 0
    data = json.loads((out / "validation.json").read_text())
    assert [r["controller"] for r in data["unlimited"]] == list(validation.VALIDATION_CONTROLLERS)
    assert all(r["passes"] and r["supply_v"] is None for r in data["unlimited"])
    assert all(r["supply_v"] == 15.0 for r in data["supply_15v"])
    assert {n for n, _ in searched} == {*controllers.available(), validation.PROJECT_BT4}
    assert all(s == 15.0 for _, s in searched)
    report = (out / "report.md").read_text()
    for name in validation.VALIDATION_CONTROLLERS:
        assert (out / f"tilt_{name}.png").stat().st_size > 10_000
        assert f"![{name}](tilt_{name}.png)" in report
    assert (
        "## Every controller" in report and "paper_dpp4" in report.split("## Every controller")[1]
    )
    assert [r["controller"] for r in data["controllers_table"]] == ["paper_dpp4"] * 2
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_validate_cli_fails_when_the_check_fails(
    tmp_path: Path, monkeypatch, capsys, one_table_row
) -> None:
    """A controller outside the discrete-loop bound: report written, FAIL shown, exit code 1.

    The bound is lowered below the nominal NRMS (~5e-7) so that the real run fails it.
    """
    monkeypatch.setattr(validation, "VALIDATION_CONTROLLERS", ("paper_dpp4",))
    monkeypatch.setattr(validation, "DISCRETE_NRMS_TARGET", 1e-9)
    monkeypatch.setattr(
        validation,
        "capture_at",
        lambda name, supply_v, *loop_options: capture_angle(
            None, name=name, supply_v=supply_v, simulate=_threshold_sim(1.0, [])
        ),
    )
    out = tmp_path / "val"
    assert main(["validate", "--out", str(out), "--jobs", "1"]) == 1
    assert "validation FAILED" in capsys.readouterr().err
    data = json.loads((out / "validation.json").read_text())
    assert data["unlimited"][0]["passes"] is False
    assert data["unlimited"][0]["nrms_discrete"] > 1e-9
    assert "**FAIL**" in (out / "report.md").read_text()


def test_validate_model_help_names_the_library_tolerance() -> None:
    """The command names the tolerance without importing MuJoCo; it is the library's."""
    from sbtwb_sim.commands import validate_model
    from sbtwb_sim.validation import model as model_validation

    assert validate_model.REL_TOL == model_validation.REL_TOL
