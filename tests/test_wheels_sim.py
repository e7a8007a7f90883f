"""The wheels model in the loop: the same experiment as the hinge, the [wheels] table, rolling."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate
from sbtwb_sim.sim.config import SimConfig
from sbtwb_sim.sim.scenario import parse_scenario
from sbtwb_sim.validation.wheels import WHEELS_NRMS_TARGET, compare_wheels_hinge, wheels_config
from sbtwb_sim.wheel_parameters import WheelParameters


def test_wheels_and_hinge_agree_on_the_one_degree_test() -> None:
    """DPP4, 15 V, default anti-windup: wheels vs hinge within the issue's 2 % NRMS."""
    cmp = compare_wheels_hinge("paper_dpp4", controllers.load("paper_dpp4"))
    assert cmp.hinge_outcome == cmp.wheels_outcome == "balanced"
    assert cmp.nrms <= WHEELS_NRMS_TARGET
    assert cmp.nrms > 0.0  # the crown radius does change the run


def test_wheels_run_starts_at_theta0_on_the_floor() -> None:
    cfg = replace(wheels_config(), model="wheels", duration_s=0.2, settle_hold_s=0.1)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="paper_dpp4")
    assert run.tilt_rad[0] == pytest.approx(math.radians(cfg.theta0_deg), abs=1e-12)
    names = run.body_names
    assert {"rear_wheel", "front_wheel", "frame", "flywheel"} <= set(names)
    rear = names.index("rear_wheel")
    # the rear hub stays at about the wheel radius above the floor (the tyre on the ground)
    hub_z = run.body_pos_m[:, rear, 2]
    assert np.all(np.abs(hub_z - WheelParameters().wheel_radius_m) < 2e-3)


def test_rolling_forward_at_one_metre_per_second() -> None:
    wheels = WheelParameters(forward_speed_m_s=1.0)
    cfg = replace(wheels_config(), model="wheels", wheels=wheels, duration_s=1.0, settle_hold_s=0.2)
    run = simulate(cfg, controllers.load("paper_dpp4"), name="paper_dpp4")
    frame = run.body_names.index("frame")
    x = run.body_pos_m[:, frame, 0]
    assert x[-1] - x[0] == pytest.approx(1.0, rel=0.02)  # 1 m/s for 1 s, no slip
    assert run.outcome != "fell"


def _doc(**tables: dict) -> dict:
    return {"scenario": {"name": "t", "controllers": ["paper_dpp4"]}, **tables}


def test_the_wheels_table() -> None:
    sc = parse_scenario(
        _doc(simulation={"model": "wheels"}, wheels={"crown_radius_m": 0.01, "friction": 0.1}),
        file="w.toml",
    )
    assert sc.config.loop.model == "wheels"
    assert sc.config.wheels == WheelParameters(crown_radius_m=0.01, friction=0.1)
    assert SimConfig().wheels == WheelParameters()


@pytest.mark.parametrize(
    ("tables", "key"),
    [
        ({"wheels": {"friction": 0.1}}, "simulation.model"),
        ({"simulation": {"model": "wheels"}, "wheels": {"grip": 1.0}}, "grip"),
        ({"simulation": {"model": "wheels"}, "wheels": {"friction": -1.0}}, "wheels.friction"),
        ({"simulation": {"model": "wheels"}, "wheels": {"crown_radius_m": 0.5}}, "crown_radius_m"),
        ({"simulation": {"model": "bicycle"}}, "simulation.model"),
    ],
)
def test_bad_wheels_keys_name_the_file_and_key(tables: dict, key: str) -> None:
    with pytest.raises(InputError) as info:
        parse_scenario(_doc(**tables), file="w.toml")
    text = str(info.value)
    assert "w.toml" in text and key in text


def test_tyre_track_sees_slip_only_on_a_slippery_floor() -> None:
    """The push near the floor (40 N for 0.1 s at 0.05 m): contact force above mu N = 13.7 N at
    mu = 0.1 (the tyres slide), far below mu N at 0.8 (they roll on the crown, no slip)."""
    from sbtwb_sim.physics.tyres import tyre_track
    from sbtwb_sim.sim.scenario import load_scenario

    cfg = replace(load_scenario("wheels_low_friction_push").variants[-1].config, duration_s=1.5)
    ctrl = controllers.load("paper_dpp4")
    slippery = simulate(cfg, ctrl, name="paper_dpp4")
    grippy_cfg = replace(cfg, wheels=replace(cfg.wheels, friction=0.8))
    grippy = simulate(grippy_cfg, ctrl, name="paper_dpp4")
    slip_lo, lift_lo = tyre_track(slippery, cfg.wheels)
    slip_hi, lift_hi = tyre_track(grippy, grippy_cfg.wheels)
    assert np.max(np.abs(slip_lo)) > 5e-3
    assert np.max(np.abs(slip_hi)) < 1e-4
    assert np.max(lift_lo) < 1e-4 and np.max(lift_hi) < 1e-4  # on the floor throughout


WHEELS_SCENARIO = """\
[scenario]
name = "short_wheels"
controllers = ["paper_dpp4"]

[simulation]
model = "wheels"
duration_s = 0.3
theta0_deg = 1.0
settle_hold_s = 0.1

[wheels]
forward_speed_m_s = 1.0

[[push]]
time_s = 0.1
force_n = 5.0
duration_s = 0.05
height_m = 0.4
"""


@pytest.mark.usefixtures("rerun_strict")
def test_a_wheels_recording_shows_the_wheels_on_the_floor(tmp_path) -> None:
    """`sbtwb run --rrd` of a wheels scenario: the wheel bodies are posed, rolling along x."""
    from sbtwb_sim import cli
    from sbtwb_sim.recording import readback

    path = tmp_path / "w.toml"
    path.write_text(WHEELS_SCENARIO, encoding="utf-8")
    out = tmp_path / "w.rrd"
    assert cli.main(["run", str(path), "--rrd", str(out)]) == 0
    rec = readback.load(out)
    t, trans = readback.component(rec, "/world/paper_dpp4/rear_wheel", "Transform3D:translation")
    pos = np.array(trans)[:, 0]
    assert len(t) == 301
    r = WheelParameters().wheel_radius_m
    assert np.all(np.abs(pos[:, 2] - r) < 2e-3)  # hub at the wheel radius: on the floor
    assert pos[-1, 0] - pos[0, 0] == pytest.approx(0.3, rel=0.02)  # 1 m/s for 0.3 s


def test_capture_model_options(capsys) -> None:
    from sbtwb_sim import cli

    assert cli.main(["capture", "paper_dpp4", "--crown-radius-m", "0.01"]) == 2
    assert "--crown-radius-m" in capsys.readouterr().err
    assert cli.main(["capture", "paper_dpp4", "--model", "wheels", "--crown-radius-m", "1"]) == 2
    assert "--crown-radius-m" in capsys.readouterr().err


def _fake_capture(seen: dict):
    """A stand-in for the capture search: records its keywords, returns a fixed result."""
    from sbtwb_sim.capture import CaptureResult

    def fake(system, *, name, supply_v, progress, **kwargs):
        seen.update(kwargs)
        progress(1.0, "balanced")
        return CaptureResult(
            controller=name,
            supply_v=supply_v,
            capture_angle_deg=1.0,
            first_failure_deg=1.05,
            resolution_deg=0.05,
            bracket_deg=(0.0, 29.95),
            duration_s=10.0,
            top_captured=False,
            monotonic=True,
            violations=[],
            trials=[(1.0, "balanced")],
        )

    return fake


def test_capture_records_the_model_and_the_crown_radius(monkeypatch, capsys) -> None:
    import json

    import sbtwb_sim.capture as capture_mod
    from sbtwb_sim import cli

    seen: dict = {}
    monkeypatch.setattr(capture_mod, "capture_angle", _fake_capture(seen))
    argv = ["capture", "paper_dpp4", "--model", "wheels", "--crown-radius-m", "0.01"]
    assert cli.main([*argv, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["model"] == "wheels" and rec["crown_radius_m"] == 0.01
    assert seen["simulate"] is not None  # the search runs on the wheels model
    assert cli.main(argv) == 0
    out = capsys.readouterr()
    assert "model wheels (crown radius 0.01 m)" in out.out
    assert "model wheels (crown radius 0.01 m)" in out.err  # the heading line
    assert cli.main(["capture", "paper_dpp4", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["model"] == "hinge" and rec["crown_radius_m"] is None
    assert cli.main(["capture", "paper_dpp4", "--model", "wheels", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["crown_radius_m"] == 0.02  # the documented default


def test_validate_report_wheels_section() -> None:
    from sbtwb_sim.validation.report import _wheels_section
    from sbtwb_sim.validation.wheels import WheelsHingeComparison

    rows = [
        WheelsHingeComparison("a", 0.01, "balanced", "balanced", 1.0, 1.1, 15.0, 15.0),
        WheelsHingeComparison("b", 0.05, "fell", "balanced", None, 2.0, 15.0, 15.0),
    ]
    text = "\n".join(_wheels_section(rows))
    assert "| a | balanced | balanced | 1.000 % | yes | 1.000 / 1.100 |" in text
    assert "| b | fell | balanced | 5.000 % | **no** | - / 2.000 |" in text


@pytest.mark.slow
def test_validate_model_wheels_report(tmp_path, monkeypatch) -> None:
    """`sbtwb validate --model wheels`: the wheels section in report.md and validation.json (the
    capture searches stubbed, as in tests/test_validation.py)."""
    import json

    from sbtwb_sim import cli
    from sbtwb_sim.capture import CaptureResult
    from sbtwb_sim.validation import linear as validation

    def no_capture(name, supply_v, *args):
        return CaptureResult(name, supply_v, 1.0, 1.05, (0.0, 29.95), 0.05, 10.0, False, True)

    monkeypatch.setattr(validation, "capture_at", no_capture)
    out = tmp_path / "val"
    assert cli.main(["validate", "--out", str(out), "--jobs", "1", "--model", "wheels"]) == 0
    data = json.loads((out / "validation.json").read_text())
    runs = data["wheels_vs_hinge"]["runs"]
    assert [r["controller"] for r in runs] == list(validation.VALIDATION_CONTROLLERS)
    assert all(r["passes"] and r["nrms"] <= WHEELS_NRMS_TARGET for r in runs)
    assert "## The bicycle on its wheels against the hinge model" in (out / "report.md").read_text()


def test_simulate_batch_runs_wheels_bicycles_together() -> None:
    """Three wheels runs in one batch (one MjModel) give each run's own result."""
    from sbtwb_sim.loop import simulate_batch

    base = replace(wheels_config(), model="wheels", duration_s=1.0, settle_hold_s=0.2)
    configs = [
        base,
        replace(base, theta0_deg=-0.5, wheels=WheelParameters(crown_radius_m=0.01)),
        replace(base, theta0_deg=0.2, wheels=WheelParameters(forward_speed_m_s=1.0)),
    ]
    ctrl = controllers.load("paper_dpp4")
    together = simulate_batch(configs, ctrl, name="paper_dpp4")
    for cfg, run in zip(configs, together, strict=True):
        alone = simulate(cfg, ctrl, name="paper_dpp4")
        assert run.outcome == alone.outcome
        np.testing.assert_allclose(run.tilt_rad, alone.tilt_rad, atol=1e-6)
    frame = together[2].body_names.index("frame")
    assert together[2].body_pos_m[-1, frame, 0] == pytest.approx(1.0, rel=0.02)  # rolling
