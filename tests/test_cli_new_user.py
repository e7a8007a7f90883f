"""What a new user still tripped over: interrupts, resume, temporary paths, start-up, display.

One test (or a few) per defect; the interrupt of every command at every point is in
``test_cli_interrupts.py``.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from sbtwb_sim import fileio
from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError
from sbtwb_sim.paths import project_root
from sbtwb_sim.task.outcome import settling_time
from sbtwb_sim.testpoints import ENV

ROOT = project_root()


def _one_line(err: str, start: str = "sbtwb: error: ") -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(start) and "Traceback" not in err, err
    return lines[0]


# -- Ctrl-C inside a simulation: one line, 130 ------------------------------------------------


def test_ctrl_c_inside_a_capture_search_is_one_line_and_130(monkeypatch, capsys) -> None:
    monkeypatch.setenv(ENV, "simulating:INT")
    assert main(["capture", "paper_r15", "--json"]) == 130
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines()[-1] == "sbtwb: interrupted"
    assert "Traceback" not in captured.err and "SimulationInterrupted" not in captured.err


def test_the_worker_pool_stops_within_seconds_of_ctrl_c() -> None:
    from sbtwb_sim.workers import interruptible_pool

    threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt), interruptible_pool(2) as pool:
        futures = [pool.submit(time.sleep, 30) for _ in range(6)]
        for future in futures:
            future.result()
    assert time.perf_counter() - start < 5  # not the 30 s of a task, nor the queue's 90 s


# -- an interrupted run's JSON says interrupted -----------------------------------------------


def test_an_interrupted_runs_json_outcome_is_interrupted(monkeypatch, capsys) -> None:
    monkeypatch.setenv(ENV, "simulating:INT")
    assert main(["run", "push_sweep", "--controller", "paper_r15", "--json"]) == 130
    doc = json.loads(capsys.readouterr().out)
    last = doc["runs"][-1]
    assert doc["interrupted"] is True and last["interrupted"] is True
    assert last["outcome"] == "interrupted"
    assert last["settling_time_s"] is None  # cut before the 0.5 s hold could be seen


def test_a_record_shorter_than_the_hold_has_not_settled() -> None:
    t = np.arange(0.0, 0.234, 0.001)  # 0.233 s of samples, all upright
    assert settling_time(t, np.zeros_like(t), band_rad=0.01, hold_s=0.5) is None
    assert settling_time(t, np.zeros_like(t), band_rad=0.01, hold_s=0.2) == 0.0


# -- campaign --resume on a new folder ---------------------------------------------------------


def test_resume_of_a_folder_without_a_campaign_is_refused(tmp_path, capsys) -> None:
    out = tmp_path / "new"
    argv = ["campaign", "paper_uncertainty", "--out", str(out), "--resume", "--workers", "1"]
    assert main(argv) == 2
    line = _one_line(capsys.readouterr().err)
    assert "--resume" in line and str(out) in line
    assert not out.exists()  # nothing started


# -- errors name the user's path, not a temporary one -----------------------------------------


def test_a_failed_write_names_the_target_not_the_temporary_file(tmp_path, monkeypatch) -> None:
    def refuse(src, dst):
        raise PermissionError(errno.EPERM, "Operation not permitted", str(src))

    monkeypatch.setattr(fileio.os, "replace", refuse)
    target = tmp_path / "d.toml"
    with pytest.raises(OSError) as info:
        fileio.write_atomic(target, "x = 1\n")
    assert info.value.filename == str(target)
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_in_a_staged_folder_names_the_output_folder(tmp_path) -> None:
    out = tmp_path / "c"
    with pytest.raises(OSError) as info, fileio.staged_folder(out) as stage:
        (stage / "sub").mkdir()
        (stage / "sub" / "x.c").mkdir()
        fileio.write_atomic(stage / "sub" / "x.c", "int x;\n")  # a folder where the file goes
    assert info.value.filename == str(out / "sub" / "x.c")
    assert list(tmp_path.iterdir()) == []


def test_design_checks_its_output_before_designing(tmp_path, monkeypatch, capsys) -> None:
    import sbtwb_sim.design as design

    monkeypatch.setattr(design, "design", lambda *a, **k: pytest.fail("designed anyway"))
    folder = tmp_path / "ro"
    folder.mkdir()
    real = fileio.tempfile.NamedTemporaryFile

    def probe(*args, **kwargs):
        if Path(kwargs.get("dir", ".")) == folder:
            raise PermissionError(errno.EACCES, "Permission denied")
        return real(*args, **kwargs)

    monkeypatch.setattr(fileio.tempfile, "NamedTemporaryFile", probe)
    spec = str(ROOT / "designs" / "lqg_15v.toml")
    assert main(["design", spec, "--out", str(folder / "d.toml")]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "--out" in line and str(folder / "d.toml") in line and "Permission denied" in line


# -- start-up: a bad value is reported before the numerical libraries load --------------------

HEAVY = ("control", "scipy", "mujoco", "matplotlib", "slycot")


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "no_such_scenario"],
        ["analyze", "paper_dpp"],
        ["capture", "paper_r15", "--supply", "x"],
        ["export", "paper_dpp4", "--rate", "-1", "--out", "c"],
        ["campaign", "no_such_campaign", "--out", "c"],
        ["run", "push", "--current-limit-a", "-3"],
        ["campaign", "paper_uncertainty", "--out", "c", "--samples", "0"],
        ["design", str(ROOT / "designs" / "lqg_15v.toml"), "--out", "d.txt"],
        ["run", "push", "--seed", "-1"],
        ["analyze", "paper_dpp4", "--duration", "-1"],
        ["capture", "paper_dpp4", "--crown-radius-m", "0.01"],
    ],
    ids=lambda a: " ".join(a[:2]),
)
def test_a_bad_value_is_reported_before_the_heavy_imports(argv, tmp_path) -> None:
    script = (
        "import sys; from sbtwb_sim.cli import main; code = main(sys.argv[1:]); "
        f"print(code, [m for m in {HEAVY!r} if m in sys.modules])"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run(
        [sys.executable, "-c", script, *argv],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.stdout.strip() == "2 []", done.stdout + done.stderr
    _one_line(done.stderr)


# -- --spawn with a display that does not answer ----------------------------------------------


def test_spawn_with_an_unreachable_display_fails_at_once(tmp_path, monkeypatch, capsys) -> None:
    from sbtwb_sim import loop

    viewer = tmp_path / "bin" / "rerun"
    viewer.parent.mkdir()
    viewer.write_text("#!/bin/sh\n", encoding="utf-8")
    viewer.chmod(0o755)
    monkeypatch.setenv("PATH", f"{viewer.parent}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("DISPLAY", ":97")  # no X server there
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(loop, "simulate", lambda *a, **k: pytest.fail("simulated anyway"))
    assert not Path("/tmp/.X11-unix/X97").exists()
    rrd = tmp_path / "s.rrd"
    start = time.perf_counter()
    assert main(["run", "push", "--rrd", str(rrd), "--spawn"]) == 2
    assert time.perf_counter() - start < 20
    line = _one_line(capsys.readouterr().err)
    assert "--spawn" in line and "DISPLAY = ':97'" in line and "does not answer" in line
    assert not rrd.exists()


def test_a_display_that_answers_passes_the_viewer_check(tmp_path, monkeypatch) -> None:
    from sbtwb_sim.recording import check_viewer

    viewer = tmp_path / "rerun"
    viewer.write_text("#!/bin/sh\n", encoding="utf-8")
    viewer.chmod(0o755)
    monkeypatch.setattr(sys, "platform", "linux")
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as server:
        server.bind(str(tmp_path / "wayland-1"))
        server.listen(1)
        check_viewer(
            environ={
                "WAYLAND_DISPLAY": "wayland-1",
                "XDG_RUNTIME_DIR": str(tmp_path),
                "PATH": str(tmp_path),
            }
        )
    with pytest.raises(InputError, match="does not answer"):
        check_viewer(
            environ={
                "WAYLAND_DISPLAY": "wayland-1",
                "XDG_RUNTIME_DIR": str(tmp_path),
                "PATH": str(tmp_path),
            }
        )


# -- validate: a progress bar with an ETA ------------------------------------------------------


def test_validate_shows_a_progress_bar_with_an_eta(monkeypatch, capsys) -> None:
    from sbtwb_sim.commands import validate

    bar = validate._Progress(total=4)
    assert bar.bar is not None  # tqdm is installed with the campaign extra
    for line in ["stage one ...", "a: done", "b: done"]:
        bar(line)
    assert bar.bar.n == 2 and bar.bar.total == 4
    bar.close()
    err = capsys.readouterr().err
    assert "stage one ..." in err and "a: done" in err
    assert "2/4" in err and "<" in err  # tqdm's n/total and its [elapsed<remaining] ETA


def test_the_command_checks_samples_against_the_campaign_files_limit() -> None:
    from sbtwb_sim.campaign.spec import MAX_SAMPLES
    from sbtwb_sim.commands import campaign

    assert campaign._MAX_SAMPLES == MAX_SAMPLES


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "push"],
        ["capture", "paper_dpp4"],
        ["design", "lqg_15v", "--out", "x.toml"],
        ["analyze", "paper_dpp4"],
        ["campaign", "paper_uncertainty", "--out", "c"],
        ["validate-model", "--model", "steer"],
    ],
    ids=lambda argv: argv[0],
)
def test_a_missing_params_file_is_named_as_the_option(argv, tmp_path, monkeypatch, capsys) -> None:
    """Every command's ``--params FILE``: a missing file is reported naming ``--params``."""
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--params", "nope.toml"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert line == "sbtwb: error: --params = 'nope.toml': no such file"
    assert not list(tmp_path.iterdir())
