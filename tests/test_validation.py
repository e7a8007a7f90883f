"""MuJoCo against the linear model (NRMS <= 1 %), the capture-angle search, ``sbtwb validate``."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.sim import validation
from sbtwb_sim.sim.capture import capture_angle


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
def test_mujoco_follows_the_linear_model_within_1_percent(name: str) -> None:
    system = validation.validation_controller(name)
    cmp = validation.compare(name, system, config=validation.paper_config(None))
    assert cmp.outcome == "balanced"
    assert cmp.linear_stable
    assert cmp.window_s == pytest.approx(5.0)
    assert cmp.linear_peak_tilt_deg == pytest.approx(1.0, rel=1e-12)  # the start is the peak
    assert cmp.nrms <= validation.NRMS_TARGET, f"{name}: NRMS {100 * cmp.nrms:.3f} %"
    # not trivially zero: two different models (discrete controller, MuJoCo integrator)
    assert cmp.nrms > 0.0


def test_the_15v_supply_breaks_the_linear_prediction() -> None:
    system = validation.validation_controller("paper_dpp4")
    cmp = validation.compare("paper_dpp4", system, config=validation.paper_config(15.0))
    assert cmp.sim_peak_voltage_v <= 15.0 + 1e-12
    assert cmp.saturated_fraction > 0.0
    assert cmp.linear_peak_voltage_v > 15.0  # the linear loop asks far more than the supply
    assert cmp.nrms > validation.NRMS_TARGET


def test_project_bt4_is_a_4th_order_balanced_truncation() -> None:
    system = validation.validation_controller(validation.PROJECT_BT4)
    assert system.nstates == 4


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


def test_validate_cli_writes_the_report(tmp_path: Path, monkeypatch) -> None:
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
    assert not list(out.glob(".*"))  # no temporary files left behind
