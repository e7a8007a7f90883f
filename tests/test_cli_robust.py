"""The command line as a new user meets it (issue 13, "Tried as a new user would").

One test (or a few) per defect of the issue's list: bad input is one line with exit code 2 and no
traceback, a closed pipe is a quiet exit, files are written atomically with the umask's mode,
output folders are staged, progress is on stderr, and the messages name the fix.
"""

from __future__ import annotations

import ast
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from short_scenario import short_scenario

from sbtwb_sim import fileio, loop
from sbtwb_sim.cli import build_parser, main
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import SimulationInterrupted, simulate
from sbtwb_sim.paths import project_root
from sbtwb_sim.sim.scenario import load_scenario

ROOT = project_root()
SRC = ROOT / "src" / "sbtwb_sim"


def _one_line_error(err: str) -> str:
    """The stderr of a bad-input exit: exactly one line, ``sbtwb: error: ...``, no traceback."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sbtwb: error: ") and "Traceback" not in err
    return lines[0]


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


# -- 1. --spawn without a viewer ------------------------------------------------------------


def test_spawn_without_a_display_fails_at_once(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(loop, "simulate", lambda *a, **k: pytest.fail("simulated anyway"))
    rrd = tmp_path / "s.rrd"
    t0 = time.perf_counter()
    assert main(["run", "push", "--rrd", str(rrd), "--spawn"]) == 2
    assert time.perf_counter() - t0 < 30  # at once: no simulation, no viewer waited for
    line = _one_line_error(capsys.readouterr().err)
    assert "--spawn" in line and "DISPLAY" in line and "rerun PATH" in line
    assert list(tmp_path.iterdir()) == []  # no recording, no hidden .part file


def test_check_viewer_needs_the_executable(tmp_path, monkeypatch) -> None:
    from sbtwb_sim.recording import check_viewer

    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(InputError, match="'rerun' is not on PATH"):
        check_viewer(environ={"DISPLAY": ":0", "PATH": str(tmp_path)})
    exe = tmp_path / "rerun"
    exe.write_text("#!/bin/sh\n", encoding="utf-8")
    exe.chmod(0o755)
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)  # a display that answers
    server.bind(str(tmp_path / "wayland-0"))
    server.listen(1)
    with server:
        env = {"WAYLAND_DISPLAY": str(tmp_path / "wayland-0"), "PATH": str(tmp_path)}
        check_viewer(environ=env)  # display and viewer: fine
    with pytest.raises(InputError, match="no display"):
        check_viewer(environ={"PATH": str(tmp_path)})


def test_sigterm_leaves_no_part_file(tmp_path) -> None:
    """SIGTERM during `run --rrd` is handled as Ctrl-C: what ran is recorded, nothing hidden."""
    scenario = short_scenario(tmp_path, "push", 30.0)
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-m", "sbtwb_sim.cli", "run", str(scenario), "--rrd", "s.rrd"],
        cwd=out,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        line = ""
        while "[1/" not in line and time.monotonic() < deadline:  # the first run has started
            line = proc.stderr.readline()  # type: ignore[union-attr]
            if not line and proc.poll() is not None:
                break
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert [p.name for p in out.iterdir()] == ["s.rrd"]  # the recording, no .part beside it


def test_sigterm_is_handled_as_ctrl_c(monkeypatch, capsys) -> None:
    import sbtwb_sim.commands.capture as capture_cmd

    def killed(args):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises before this ends
        pytest.fail("SIGTERM was not turned into an interruption")

    monkeypatch.setattr(capture_cmd, "_run", killed)  # main() builds its parser after this
    assert main(["capture", "paper_dpp4"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is not None


# -- 2. no traceback: bad input, huge requests, closed pipes ---------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["analyze", "paper_r15", "--params", "{tmp}"],
        ["validate-model", "--params", "{tmp}"],
    ],
    ids=["analyze", "validate-model"],
)
def test_a_folder_as_params_is_one_line(argv, tmp_path, capsys) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert str(tmp_path) in line and "is a folder" in line


@pytest.mark.parametrize("kind", ["scenario", "controller"])
def test_a_folder_as_scenario_or_controller_says_so(kind, tmp_path, capsys) -> None:
    argv = ["run", str(tmp_path)] if kind == "scenario" else ["analyze", str(tmp_path)]
    assert main(argv) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert f"is a folder, not a {kind} file" in line and "no such" not in line


def test_absurd_duration_is_refused_with_the_cap(capsys) -> None:
    from sbtwb_sim.commands.analyze import MAX_SAMPLES, RESPONSE_DT_S

    t0 = time.perf_counter()
    assert main(["analyze", "paper_r15", "--duration", "1e7"]) == 2
    assert time.perf_counter() - t0 < 30  # refused before any array is allocated
    line = _one_line_error(capsys.readouterr().err)
    assert (
        "--duration = 10000000.0" in line and f"at most {MAX_SAMPLES * RESPONSE_DT_S:g} s" in line
    )


def test_long_analyze_shows_progress_on_stderr(capsys) -> None:
    assert main(["analyze", "paper_dpp4", "--duration", "61"]) == 0
    captured = capsys.readouterr()
    progress = [line for line in captured.err.splitlines() if "response:" in line]
    assert progress and progress[-1].endswith("100 %")
    assert "response:" not in captured.out and "window 61 s" in captured.out


def test_memory_error_is_one_line(monkeypatch, capsys) -> None:
    import sbtwb_sim.commands.analyze as analyze_cmd

    def too_big(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(analyze_cmd, "analyze_record", too_big)
    assert main(["analyze", "paper_r15"]) == 2
    assert "not enough memory" in _one_line_error(capsys.readouterr().err)


class _ClosedPipe:
    """A stdout whose reader has gone: every write raises BrokenPipeError."""

    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self) -> None:
        raise BrokenPipeError(32, "Broken pipe")

    def fileno(self) -> int:
        raise OSError("no file descriptor")


@pytest.mark.parametrize(
    "argv",
    [["validate-model"], ["reduce", "paper_r15", "--method", "balanced", "--order", "15"]],
    ids=["validate-model", "reduce"],
)
def test_broken_pipe_is_a_quiet_exit(argv, monkeypatch, capsys) -> None:
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    assert main(argv) == 141
    assert capsys.readouterr().err == ""


def test_closed_pipe_in_a_real_process() -> None:
    """`sbtwb reduce ... | head -0`: the reader is gone before the first line; no traceback.

    One real process (the in-process test above covers validate-model the same way).
    """
    argv = ["reduce", "paper_r15", "--method", "balanced", "--order", "15"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "sbtwb_sim.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # type: ignore[union-attr]
    err = proc.stderr.read().decode()  # type: ignore[union-attr]
    proc.wait(timeout=120)
    assert err == "" and proc.returncode == 141


# -- 4, 5, 9. one atomic-write helper, modes, staged folders ---------------------------------


def test_write_atomic_gives_the_umask_mode_and_leaves_nothing(tmp_path, umask_022) -> None:
    target = fileio.write_atomic(tmp_path / "a.json", "{}\n")
    fileio.write_atomic(tmp_path / "b.png", b"\x89PNG")
    assert target.read_text(encoding="utf-8") == "{}\n"
    assert {p.name for p in tmp_path.iterdir()} == {"a.json", "b.png"}
    for p in tmp_path.iterdir():
        assert p.stat().st_mode & 0o777 == 0o644


def test_write_atomic_respects_a_stricter_umask(tmp_path) -> None:
    old = os.umask(0o077)
    try:
        path = fileio.write_atomic(tmp_path / "private.txt", "x")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o600


def test_write_atomic_removes_its_temp_file_on_failure(tmp_path, monkeypatch) -> None:
    (tmp_path / "keep.toml").write_text("old", encoding="utf-8")

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(fileio.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        fileio.write_atomic(tmp_path / "keep.toml", "new")
    assert [p.name for p in tmp_path.iterdir()] == ["keep.toml"]
    assert (tmp_path / "keep.toml").read_text(encoding="utf-8") == "old"


def test_temp_names_are_unique(tmp_path) -> None:
    a = fileio.new_temp_file(tmp_path / "x.rrd")
    b = fileio.new_temp_file(tmp_path / "x.rrd")
    assert a != b and a.parent == b.parent == tmp_path and a.name.startswith(".x.rrd.")


def test_reduce_save_onto_a_folder_leaves_no_temp_file(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.toml").mkdir()
    argv = ["reduce", "paper_r15", "--method", "balanced", "--order", "4", "--save", "d.toml"]
    assert main(argv) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "--save = 'd.toml'" in line and "is a folder" in line
    assert [p.name for p in tmp_path.iterdir()] == ["d.toml"]


def test_controller_and_parameter_files_are_0644(tmp_path, umask_022) -> None:
    from sbtwb_sim import controllers
    from sbtwb_sim.plant import BikeParameters, load_parameters, save_parameters

    c = controllers.save(controllers.load("paper_dpp4"), tmp_path / "c.toml")
    p = tmp_path / "p.toml"
    save_parameters(BikeParameters(), p)
    assert load_parameters(p) == BikeParameters()
    for path in (c, p):
        assert path.stat().st_mode & 0o777 == 0o644
    assert {q.name for q in tmp_path.iterdir()} == {"c.toml", "p.toml"}


def test_staged_folder_on_interrupt_leaves_nothing(tmp_path) -> None:
    out = tmp_path / "report"
    with pytest.raises(KeyboardInterrupt), fileio.staged_folder(out) as stage:
        fileio.write_atomic(stage / "report.md", "half")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_staged_folder_replaces_files_and_keeps_others(tmp_path, umask_022) -> None:
    out = tmp_path / "report"
    out.mkdir()
    (out / "report.md").write_text("old", encoding="utf-8")
    (out / "mine.txt").write_text("user's", encoding="utf-8")
    with fileio.staged_folder(out) as stage:
        assert stage.parent == tmp_path and stage.name.startswith(".report.")
        fileio.write_atomic(stage / "report.md", "new")
    assert (out / "report.md").read_text(encoding="utf-8") == "new"
    assert (out / "mine.txt").read_text(encoding="utf-8") == "user's"
    assert [p.name for p in tmp_path.iterdir()] == ["report"]
    assert (out / "report.md").stat().st_mode & 0o777 == 0o644


def test_new_staged_folder_has_the_umask_mode(tmp_path, umask_022) -> None:
    with fileio.staged_folder(tmp_path / "new") as stage:
        fileio.write_atomic(stage / "a.txt", "a")
    assert (tmp_path / "new").stat().st_mode & 0o777 == 0o755


def test_validate_interrupted_leaves_no_half_written_folder(tmp_path, monkeypatch, capsys):
    import sbtwb_sim.commands.validate as validate_cmd

    def half(args, out, *rest):
        fileio.write_atomic(out / "tilt_paper_r15.png", b"\x89PNG")
        raise KeyboardInterrupt

    monkeypatch.setattr(validate_cmd, "_build", half)
    assert main(["validate", "--out", str(tmp_path / "v")]) == 130
    assert list(tmp_path.iterdir()) == []
    capsys.readouterr()


def test_out_that_is_a_file_is_one_line(tmp_path, capsys) -> None:
    (tmp_path / "f").write_text("", encoding="utf-8")
    assert main(["validate", "--out", str(tmp_path / "f")]) == 2
    assert "is a file, not a folder" in _one_line_error(capsys.readouterr().err)


# -- 7. interrupted runs ---------------------------------------------------------------------


def _interrupt_second(monkeypatch) -> None:
    calls = []

    def ctrl_c(fraction: float) -> None:
        if fraction >= 0.25:
            raise KeyboardInterrupt

    def fake(config, controller, *, name, params=None, progress=None, **kwargs):
        calls.append(name)
        # the second run is cut by a Ctrl-C inside the loop: its partial result is the loop's own
        hook = ctrl_c if len(calls) == 2 else None
        return simulate(config, controller, name=name, params=params, progress=hook, **kwargs)

    monkeypatch.setattr(loop, "simulate", fake)


def test_interrupted_run_is_labelled_in_the_table(tmp_path, monkeypatch, capsys) -> None:
    _interrupt_second(monkeypatch)
    assert main(["run", str(short_scenario(tmp_path, "push", 1.2))]) == 130
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("paper_")]
    assert len(rows) == 2
    assert "interrupted" not in rows[0] and rows[1].split()[1] == "interrupted"
    stopped = re.search(r"interrupted: paper_dpp5 stopped at t = ([0-9.]+) s", out)
    assert stopped and 0.0 < float(stopped[1]) < 1.2


def test_interrupted_run_is_marked_in_the_json(tmp_path, monkeypatch, capsys) -> None:
    _interrupt_second(monkeypatch)
    assert main(["run", str(short_scenario(tmp_path, "push", 1.2)), "--json"]) == 130
    doc = json.loads(capsys.readouterr().out)
    assert [r["interrupted"] for r in doc["runs"]] == [False, True]


def test_simulate_marks_its_partial_result(monkeypatch) -> None:
    """A Ctrl-C inside the loop: the partial RunResult says it was interrupted."""
    config = load_scenario("push").variants[0].config
    from sbtwb_sim import controllers

    def ctrl_c(fraction: float) -> None:
        if fraction > 0.1:
            raise KeyboardInterrupt

    with pytest.raises(SimulationInterrupted) as info:
        simulate(config, controllers.load("paper_dpp4"), name="x", progress=ctrl_c)
    partial = info.value.partial
    assert partial.interrupted and partial.summary()["interrupted"] is True
    assert 0 < partial.time_s[-1] < config.duration_s


# -- 8. controller errors keep file and key --------------------------------------------------


def test_run_controller_error_is_the_analyze_error(tmp_path, monkeypatch, capsys) -> None:
    bad = tmp_path / "x.toml"
    bad.write_text("[transfer_function]\nnum = [1.0, inf]\nden = [1.0, 2.0]\n", encoding="utf-8")
    assert main(["analyze", str(bad)]) == 2
    analyze_line = _one_line_error(capsys.readouterr().err)
    assert main(["run", "push", "--controller", str(bad)]) == 2
    run_line = _one_line_error(capsys.readouterr().err)
    assert run_line == analyze_line
    assert str(bad) in run_line and "transfer_function.num" in run_line


# -- 10. readable analyze output -------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper_r15", "paper_dpp3"])
def test_analyze_text_is_readable(name, capsys) -> None:
    assert main(["analyze", name, "--theta0-deg", "2"]) == 0
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines()) <= 100
    assert not re.search(r"STABLE: stable|UNSTABLE: unstable|MARGINAL: marginal", out)
    counts = re.search(r"predicted unstable closed-loop poles (\S+), by\s+eigenvalues (\S+):", out)
    assert counts and re.fullmatch(r"\d+", counts[1]) and counts[2].rstrip(":").isdigit()
    assert "response from theta0 = 2 deg: peak |theta| " in out  # deg in, deg out
    assert " rad:" not in out


def test_analyze_shows_an_unbounded_gain_as_inf() -> None:
    from sbtwb_sim.commands.analyze import _text

    rec = {
        "controller": "c",
        "description": {"order": 1},
        "params": "Table I",
        "verdict": {"label": "stable", "text": "stable: fine", "judged_poles": [-1.0]},
        "margins": {
            "defined": True,
            "gain_lower": None,
            "gain_upper": None,
            "gain_lower_db": None,
            "gain_upper_db": None,
            "gain_interval_checked": False,
            "phase_margin_deg": None,
            "phase_margin_omega": None,
            "delay_margin_s": None,
            "delay_margin_omega": None,
            "gain_crossovers": [],
            "nyquist": {
                "winding_ccw": 1.0,
                "open_loop_rhp_poles": 1,
                "predicted_unstable": 1e-7,
                "eigenvalue_unstable": 0,
                "consistent": True,
            },
        },
        "response": {
            "overshoot": 0.0,
            "oscillations": 0,
            "zero_crossings": 0,
            "extrema": 0,
            "settling_time_s": None,
            "peak_abs_voltage_v": 1.0,
        },
        "theta0_deg": 1.0,
        "peak_abs_tilt_deg": 1.0,
        "duration_s": 5.0,
    }
    rec["verdict"]["axis_modes"] = []
    text = _text(rec)
    assert "k in (0, inf)  [-inf dB, inf dB]" in text
    assert "predicted unstable closed-loop poles 0" in text
    assert "STABLE: fine" in text and "settling (2 % of theta0) never" in text
    assert "delay margin: inf" in text


def test_fmt_count_keeps_a_non_integer_visible() -> None:
    from sbtwb_sim.formatting import fmt, fmt_count

    assert fmt_count(-2.51e-06) == "0" and fmt_count(3.0000001) == "3"
    assert fmt_count(2.5) == "2.5 (not an integer)"
    assert fmt(float("inf")) == "inf" and fmt(None) == "-" and fmt(7) == "7"


# -- 11. help text and capture's angle -------------------------------------------------------


def _subparsers() -> dict:
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return dict(action.choices)


def test_no_help_text_shows_a_doubled_percent_sign() -> None:
    for name, sub in _subparsers().items():
        assert "%%" not in sub.format_help(), name


def test_capture_prints_the_angles_tried(monkeypatch, capsys) -> None:
    import sbtwb_sim.capture as capture_mod

    tried = [(29.95, "fell"), (0.05, "balanced"), (0.955078125, "balanced"), (0.984375, "fell")]

    def fake(system, *, name, supply_v, progress, **kwargs):
        for theta0, outcome in tried:
            progress(theta0, outcome)
        return capture_mod.CaptureResult(
            controller=name,
            supply_v=supply_v,
            capture_angle_deg=0.955078125,
            first_failure_deg=0.984375,
            resolution_deg=0.05,
            bracket_deg=(0.0, 29.95),
            duration_s=10.0,
            top_captured=False,
            monotonic=True,
            violations=[],
            trials=tried,
        )

    monkeypatch.setattr(capture_mod, "capture_angle", fake)
    assert main(["capture", "paper_dpp4"]) == 0
    captured = capsys.readouterr()
    assert "capture angle 0.9551 deg" in captured.out and "0.9844 deg" in captured.out
    assert "0.96 deg" not in captured.out
    assert "0.9551 deg: balanced" in captured.err and "0.9844 deg: fell" in captured.err


# -- 13. the stale model names the command ---------------------------------------------------


def test_stale_model_names_the_regeneration_command(tmp_path, monkeypatch, capsys) -> None:
    import sbtwb_sim.physics.hinge as model_mod

    stale = tmp_path / "sbtwb.xml"
    stale.write_text(model_mod.mjcf_xml().replace("sbtwb", "sbtwb ", 1), encoding="utf-8")
    monkeypatch.setattr(model_mod, "MODEL_PATH", stale)
    assert main(["validate-model"]) == 1
    out = capsys.readouterr().out
    assert "regenerate it with `sbtwb validate-model --write-model`" in out
    assert main(["validate-model", "--write-model"]) == 0
    assert stale.read_text(encoding="utf-8") == model_mod.mjcf_xml()
    assert "differs" not in capsys.readouterr().out


# -- 12. progress on stderr ------------------------------------------------------------------


def test_validate_progress_goes_to_stderr() -> None:
    text = (SRC / "commands" / "validate.py").read_text(encoding="utf-8")
    tree = ast.parse(text)
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
            keys = {k.arg: k.value for k in node.keywords}
            assert "file" in keys and ast.unparse(keys["file"]) == "sys.stderr", ast.unparse(node)


# -- 14. the README's command table ----------------------------------------------------------


def test_readme_command_table_lists_every_option() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    rows = [line for line in readme.splitlines() if line.startswith("| `sbtwb ")]
    for name, sub in _subparsers().items():
        row = next((r for r in rows if r.startswith(f"| `sbtwb {name} ")), None)
        row = row or next((r for r in rows if r.startswith(f"| `sbtwb {name}`")), None)
        assert row is not None, f"no README row for sbtwb {name}"
        for action in sub._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help":
                    assert option in row, f"README's row for sbtwb {name} lacks {option}"


# -- item 7: imports run one way -------------------------------------------------------------


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            out.append("." * node.level + (node.module or ""))
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names]
    return out


def test_the_library_never_imports_the_commands() -> None:
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        if rel.parts[0] == "commands" or rel.name == "cli.py":
            continue
        for module in _imports(path):
            assert "commands" not in module.split("."), f"{rel} imports {module}"


def test_commands_take_formatting_from_the_neutral_module() -> None:
    for path in (SRC / "commands").glob("*.py"):
        for module in _imports(path):
            assert not module.endswith("paper.report"), f"{path.name} imports {module}"


def test_one_atomic_write_helper() -> None:
    """mkstemp / os.replace appear in fileio.py only; every other writer goes through it."""
    for path in SRC.rglob("*.py"):
        if path.name == "fileio.py":
            continue
        text = path.read_text(encoding="utf-8")
        for needle in ("mkstemp", "os.replace(", ".replace(path)", 'with_name(path.name + ".tmp'):
            assert needle not in text, f"{path.relative_to(SRC)} writes with {needle}"


def test_missing_model_names_the_regeneration_command(tmp_path, monkeypatch, capsys) -> None:
    import sbtwb_sim.physics.hinge as model_mod

    monkeypatch.setattr(model_mod, "MODEL_PATH", tmp_path / "sbtwb.xml")
    assert main(["validate-model"]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "sbtwb.xml: missing; regenerate it with `sbtwb validate-model --write-model`" in line


def test_warnings_are_one_line(monkeypatch) -> None:
    import warnings

    import sbtwb_sim.commands.capture as capture_cmd

    seen = []

    def warns(args):
        seen.append(warnings.formatwarning("unreachable\nsecond line", RuntimeWarning, "f.py", 1))
        return 0

    monkeypatch.setattr(capture_cmd, "_run", warns)
    before = warnings.formatwarning
    assert main(["capture", "paper_dpp4"]) == 0
    assert seen == ["sbtwb: warning: unreachable\n"]  # one line, no source line
    assert warnings.formatwarning is before  # restored after the command


@pytest.mark.parametrize(
    ("extra", "option"),
    [
        (["--order", "100"], "--order = 100"),
        (["--order", "4", "--method", "foo"], "--method = 'foo'"),
        (["--order", "4", "--method", "balanced", "--band", "nan"], "--band = nan"),
    ],
    ids=["order", "method", "band"],
)
def test_reduce_errors_name_the_option(extra, option, capsys) -> None:
    assert main(["reduce", "paper_r15", *extra]) == 2
    assert _one_line_error(capsys.readouterr().err).startswith(f"sbtwb: error: {option}: ")


def test_too_short_duration_names_the_option(capsys) -> None:
    assert main(["analyze", "paper_r15", "--duration", "0.0001"]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "--duration = 0.0001: must be at least 0.001 s" in line and "dt_s" not in line


def test_out_below_a_file_is_one_line(tmp_path, capsys) -> None:
    (tmp_path / "f").write_text("", encoding="utf-8")
    assert main(["paper", "--out", str(tmp_path / "f" / "x")]) == 2
    assert "is a file, not a folder" in _one_line_error(capsys.readouterr().err)


@pytest.mark.parametrize("key", ["controllers", "params"])
def test_a_folder_inside_a_scenario_says_so(key, tmp_path, capsys) -> None:
    sub = tmp_path / "sub"
    sub.mkdir()
    value = f'["{sub}"]' if key == "controllers" else f'"{sub}"'
    text = load_scenario("push").text.replace("[scenario]", f"[scenario]\n{key} = {value}", 1)
    text = re.sub(rf"(?m)^{key} = (?!{re.escape(value)}).*\n", "", text)
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["run", str(path)]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert f"scenario.{key}" in line and "is a folder, not a" in line
