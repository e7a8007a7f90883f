"""``sbtwb run``: the table, the JSON schema, sweeps, --controller, --seed, --rrd and Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import types
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from short_scenario import short_scenario

from sbtwb_sim import controllers, loop
from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import SimulationInterrupted, simulate
from sbtwb_sim.paths import scenarios_dir
from sbtwb_sim.sim.scenario import load_scenario

RUN_KEYS = {
    "controller",
    "outcome",
    "max_abs_tilt_deg",
    "settling_time_s",
    "max_abs_voltage_v",
    "saturated_fraction",
    "final_wheel_speed_rad_s",
    "energy_j",
    "mean_power_w",
    "peak_current_a",
    "physics_steps",
    "wall_s",
    "interrupted",
}


def test_paper_initial_tilt_outcomes_via_the_cli(capsys) -> None:
    """The acceptance line of the issue, through the command itself."""
    args = ["run", str(scenarios_dir() / "paper_initial_tilt.toml"), "--json"]
    args += [
        a
        for c in ("paper_r15", "paper_dpp5", "paper_dpp4", "paper_dpp3")
        for a in ("--controller", c)
    ]
    assert main(args) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)  # stdout is pure JSON: progress went to stderr
    assert doc["scenario"] == "paper_initial_tilt"
    outcome = {r["controller"]: r["outcome"] for r in doc["runs"]}
    # the paper (Figs. 5, 6): R15, DPP5 and DPP4 balance the bike, DPP3 does not; with unlimited
    # U its unstable loop (linear verdict) takes theta past the 30 deg fall limit, as the
    # independent Lagrange ODE of tests/test_stability.py confirms
    assert outcome == {
        "paper_r15": "balanced",
        "paper_dpp5": "balanced",
        "paper_dpp4": "balanced",
        "paper_dpp3": "fell",
    }
    for record in doc["runs"]:
        assert set(record) == RUN_KEYS
        assert record["physics_steps"] > 0 and record["wall_s"] > 0
    assert "paper_dpp3" in captured.err


def test_table_has_one_row_per_controller(tmp_path: Path, capsys) -> None:
    path = short_scenario(tmp_path, "push", 1.5)
    assert main(["run", str(path)]) == 0
    out = capsys.readouterr().out
    for head in ("outcome", "max|theta| deg", "settling s", "max|U| V", "saturated", "energy J"):
        assert head in out
    for name in load_scenario("push").controllers:
        assert sum(line.startswith(name + " ") for line in out.splitlines()) == 1


def test_sweep_records_carry_key_and_value(tmp_path: Path, capsys) -> None:
    path = short_scenario(tmp_path, "push_sweep", 1.5)
    assert main(["run", str(path), "--json", "--controller", "paper_dpp4"]) == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    scenario = load_scenario(path)
    assert [r["sweep_value"] for r in runs] == list(scenario.sweep_values)
    assert all(r["sweep_key"] == "push.0.force_n" and r["controller"] == "paper_dpp4" for r in runs)
    assert set(runs[0]) == RUN_KEYS | {"sweep_key", "sweep_value"}
    # a bigger push leaves a bigger tilt (until the bike falls, which the outcome says)
    peaks = [r["max_abs_tilt_deg"] for r in runs[:3]]
    assert peaks[0] == 0.0 and peaks[0] < peaks[1] < peaks[2]


def test_same_scenario_and_seed_give_identical_runs(tmp_path: Path) -> None:
    scenario = load_scenario(short_scenario(tmp_path, "sensor_noise", 1.0))
    cfg = scenario.config
    ctrl = controllers.load("paper_dpp4")
    a = simulate(cfg, ctrl, name="a")
    b = simulate(cfg, ctrl, name="a")
    for field in (
        "tilt_rad",
        "tilt_measured_rad",
        "voltage_applied_v",
        "wheel_speed_measured_rad_s",
    ):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert {k: v for k, v in a.summary().items() if k != "wall_s"} == {
        k: v for k, v in b.summary().items() if k != "wall_s"
    }
    other = simulate(scenario.with_seed(cfg.seed + 1).config, ctrl, name="a")
    assert not np.array_equal(a.tilt_measured_rad, other.tilt_measured_rad)


def test_seed_option_reaches_the_simulation(tmp_path: Path, capsys) -> None:
    path = short_scenario(tmp_path, "sensor_noise", 0.5)
    results = []
    for seed in ("5", "5", "6"):
        assert main(["run", str(path), "--json", "--controller", "paper_dpp4", "--seed", seed]) == 0
        record = json.loads(capsys.readouterr().out)["runs"][0]
        record.pop("wall_s")
        results.append(record)
    assert results[0] == results[1]
    assert results[0] != results[2]


def test_ctrl_c_prints_what_exists_and_exits_130(tmp_path: Path, monkeypatch, capsys) -> None:
    path = short_scenario(tmp_path, "push", 1.2)
    calls = []

    def interrupted(config, controller, *, name, params=None, progress=None):
        calls.append(name)
        if len(calls) == 2:
            short = replace(config, duration_s=0.3, settle_hold_s=0.1, pushes=())
            partial = simulate(short, controller, name=name)
            raise SimulationInterrupted(partial)
        return simulate(config, controller, name=name)

    monkeypatch.setattr(loop, "simulate", interrupted)
    assert main(["run", str(path), "--json"]) == 130
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["interrupted"] is True
    assert len(doc["runs"]) == 2 and len(calls) == 2  # the third run never started
    assert "interrupted" in captured.err


def _fake_recording(monkeypatch, log: list, *, unwritable: bool = False) -> None:
    module = types.ModuleType("sbtwb_sim.recording")

    def check_writable(path):
        log.append(("check", path))
        if unwritable:
            raise InputError("cannot write there", key="--rrd", value=str(path))

    def write_recording(path, scenario, runs, *, spawn=False, **extra):
        log.append(("write", path, scenario.name, [r.controller for r in runs], spawn))
        for key in ("configs", "controllers"):  # per-run extras, if the command passes them
            assert key not in extra or len(extra[key]) == len(runs)

    module.check_writable = check_writable
    module.check_viewer = lambda: log.append(("viewer",))
    module.write_recording = write_recording
    monkeypatch.setitem(sys.modules, "sbtwb_sim.recording", module)
    import sbtwb_sim

    monkeypatch.setattr(sbtwb_sim, "recording", module, raising=False)


def test_rrd_is_checked_first_and_written_with_every_run(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    path = short_scenario(tmp_path, "push", 1.2)
    log: list = []
    _fake_recording(monkeypatch, log)
    rrd = str(tmp_path / "out.rrd")
    assert main(["run", str(path), "--rrd", rrd, "--spawn", "--controller", "paper_dpp4"]) == 0
    assert log == [("check", rrd), ("viewer",), ("write", rrd, "push", ["paper_dpp4"], True)]
    capsys.readouterr()


def test_unwritable_rrd_fails_before_simulating(tmp_path: Path, monkeypatch, capsys) -> None:
    path = short_scenario(tmp_path, "push", 1.2)
    log: list = []
    _fake_recording(monkeypatch, log, unwritable=True)
    monkeypatch.setattr(loop, "simulate", lambda *a, **k: pytest.fail("simulated anyway"))
    assert main(["run", str(path), "--rrd", "/no/such/dir/x.rrd"]) == 2
    assert "--rrd" in capsys.readouterr().err


def test_bad_rrd_path_names_the_option(tmp_path: Path, monkeypatch, capsys) -> None:
    """The recording library names its parameter; the command names its option."""
    path = short_scenario(tmp_path, "push", 1.2)
    monkeypatch.setattr(loop, "simulate", lambda *a, **k: pytest.fail("simulated anyway"))
    for bad, words in (
        (tmp_path / "x.txt", "must end in .rrd"),
        (tmp_path / "missing" / "x.rrd", "does not exist"),
    ):
        assert main(["run", str(path), "--rrd", str(bad)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"--rrd = {str(bad)!r}" in err[0] and words in err[0]


def test_rrd_without_the_recording_module(tmp_path: Path, monkeypatch, capsys) -> None:
    path = short_scenario(tmp_path, "push", 1.2)
    import sbtwb_sim

    monkeypatch.setitem(sys.modules, "sbtwb_sim.recording", None)  # import fails
    monkeypatch.delattr(sbtwb_sim, "recording", raising=False)
    monkeypatch.setattr(loop, "simulate", lambda *a, **k: pytest.fail("simulated anyway"))
    assert main(["run", str(path), "--rrd", str(tmp_path / "x.rrd")]) == 2
    assert "recording not available" in capsys.readouterr().err


def test_real_sigint_leaves_output_and_recording(tmp_path: Path) -> None:
    """End to end: SIGINT during a long run -> exit 130, JSON of the partial run, a recording."""
    path = short_scenario(tmp_path, "side_wind", 120.0)
    rrd = tmp_path / "partial.rrd"
    cmd = [sys.executable, "-m", "sbtwb_sim.cli", "run", str(path), "--json", "--rrd", str(rrd)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    line = proc.stderr.readline()  # "[1/3] paper_r15 ..." once the first run starts
    assert line.startswith("[1/"), line
    time.sleep(0.5)  # well inside the 120 s run
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    doc = json.loads(out)
    assert doc["interrupted"] is True
    (run,) = doc["runs"]
    assert run["controller"] == "paper_r15" and 0 < run["physics_steps"] < 240_000
    assert rrd.is_file() and rrd.stat().st_size > 0
