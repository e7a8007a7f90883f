"""Ctrl-C and SIGTERM, sent to every command at named points of its work, end the same way.

Exit code 130, one line ``sbtwb: interrupted ...`` on stderr, no traceback, and nothing
half-written: no temporary file or folder is left, and an output that was not finished is not
there. The signal is sent by the process itself at a named point (``SBTWB_SIGNAL_AT``,
:mod:`sbtwb_sim.testpoints`), so the timing does not depend on the machine's speed:
``startup`` (before the command line is parsed), ``midway`` (a controller file read),
``simulating`` (a simulation under way, 1 % of its samples done) and ``writing`` (an output
written but not yet moved into place). The start-up cases of every command are in the default
run (a fraction of a second each); the others import the numerical libraries and simulate, so
they are ``slow``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sbtwb_sim.paths import project_root
from sbtwb_sim.testpoints import ENV, POINTS

ROOT = project_root()

#: A cheap invocation of every command (run in an empty temporary folder), the points of its
#: work it reaches, and the outputs that must not exist after an interrupt.
COMMANDS: dict[str, tuple[list[str], tuple[str, ...], tuple[str, ...]]] = {
    "run": (
        ["run", "initial_tilt_15v", "--controller", "paper_r15", "--rrd", "r.rrd"],
        ("startup", "midway", "simulating", "writing"),
        ("r.rrd",),
    ),
    "capture": (["capture", "paper_r15", "--json"], ("startup", "midway", "simulating"), ()),
    "analyze": (["analyze", "paper_r15", "--json"], ("startup", "midway"), ()),
    "reduce": (
        ["reduce", "paper_r15", "--order", "3", "--save", "r3.toml"],
        ("startup", "midway", "writing"),
        ("r3.toml",),
    ),
    "export": (
        ["export", "paper_dpp4", "--rate", "1000", "--out", "c"],
        ("startup", "midway", "writing"),
        ("c",),
    ),
    "design": (
        ["design", str(ROOT / "designs" / "lqg_15v.toml"), "--out", "d.toml"],
        ("startup", "simulating"),
        ("d.toml",),
    ),
    "campaign": (
        ["campaign", "paper_uncertainty", "--out", "camp", "--samples", "2", "--workers", "1"],
        ("startup", "midway", "simulating", "writing"),
        ("camp/summary.json", "camp/report.md"),
    ),
    "validate": (["validate", "--out", "v", "--jobs", "1"], ("startup", "simulating"), ("v",)),
    "validate-model": (  # SBTWB_ROOT is the temporary folder: models/ is written there
        ["validate-model", "--write-model", "--json"],
        ("startup", "midway", "writing"),
        ("models/sbtwb.xml",),
    ),
    "paper": (["paper", "--out", "p"], ("startup", "midway"), ("p",)),
    "learn": (  # the whole search takes minutes: only its start-up is interrupted here
        ["learn", str(ROOT / "learn" / "ars_balance.toml"), "--out", "l.toml"],
        ("startup",),
        ("l.toml", "l_learning.png"),
    ),
}

#: Outputs finished (complete, not half-written) by an interrupt at a point: a run cut short by
#: Ctrl-C still records what was simulated.
#: The model file is rewritten before the comparison that reaches ``midway``.
FINISHED = {("run", "simulating"): ("r.rrd",), ("validate-model", "midway"): ("models/sbtwb.xml",)}

CASES = [
    pytest.param(
        name,
        point,
        sig,
        id=f"{name}-{point}-{sig}",
        marks=() if point == "startup" else (pytest.mark.slow,),
    )
    for name, (_, points, _) in COMMANDS.items()
    for point in points
    for sig in ("INT", "TERM")
]


def _leftovers(folder: Path) -> list[str]:
    """Temporary files or folders of an output that was being written."""
    return [
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if (p.name.startswith(".") and p.name.endswith((".part", ".tmp"))) or ".probe" in p.name
    ]


def _sbtwb(
    args: list[str], cwd: Path, env: dict[str, str], timeout: float
) -> subprocess.CompletedProcess[str]:
    script = "import sys; from sbtwb_sim.cli import main; sys.exit(main())"
    return subprocess.run(
        [sys.executable, "-c", script, *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_every_command_has_an_interrupt_case() -> None:
    from sbtwb_sim.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "==SUPPRESS==" and a.choices)
    assert set(sub.choices) == set(COMMANDS)
    assert {p for _, points, _ in COMMANDS.values() for p in points} == set(POINTS)


@pytest.mark.parametrize(("name", "point", "sig"), CASES)
def test_interrupt_exits_130_with_one_line_and_nothing_half_written(
    name: str, point: str, sig: str, tmp_path: Path
) -> None:
    args, _, outputs = COMMANDS[name]
    env = {**os.environ, ENV: f"{point}:{sig}", "PYTHONPATH": str(ROOT / "src")}
    if name == "validate-model":  # --write-model writes ROOT/models/: not the source tree's
        (tmp_path / "models").mkdir()
        env["SBTWB_ROOT"] = str(tmp_path)
    done = _sbtwb(args, tmp_path, env, timeout=30 if point == "startup" else 600)
    err = done.stderr
    assert done.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "Exception ignored" not in err, err[-2000:]
    said = [line for line in err.splitlines() if line.startswith("sbtwb: interrupted")]
    assert len(said) == 1 and err.rstrip().splitlines()[-1] == said[0], err[-2000:]
    assert _leftovers(tmp_path) == []
    finished = FINISHED.get((name, point), ())
    assert [o for o in outputs if (tmp_path / o).exists() and o not in finished] == []
    assert all((tmp_path / o).stat().st_size > 0 for o in finished)
