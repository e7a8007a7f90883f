"""The loop's structure: small functions, a task and sensors without MuJoCo, one drive."""

from __future__ import annotations

import ast
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sbtwb_sim.physics.drive import Drive, DriveBank, voltage_bounds
from sbtwb_sim.plant import BikeParameters

SRC = Path(__file__).resolve().parent.parent / "src" / "sbtwb_sim"
FILES = [
    *sorted((SRC / "loop").glob("*.py")),
    *sorted((SRC / "task").glob("*.py")),
    SRC / "physics" / "drive.py",
    SRC / "discrete.py",
    SRC / "sensors.py",
]


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_function_over_80_lines(path: Path) -> None:
    tree = ast.parse(path.read_text())
    long = [
        (node.name, node.end_lineno - node.lineno + 1)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.end_lineno - node.lineno + 1 > 80
    ]
    assert not long


def test_the_task_the_sensors_and_the_drive_need_no_mujoco() -> None:
    modules = [
        "sbtwb_sim.task.schedule",
        "sbtwb_sim.task.termination",
        "sbtwb_sim.task.judge",
        "sbtwb_sim.sensors",
        "sbtwb_sim.physics.drive",
        "sbtwb_sim.discrete",
    ]
    code = f"import sys\nfor m in {modules!r}: __import__(m)\nprint('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_drive_bank_is_each_drive() -> None:
    """The batch's bounds, elementwise, equal each driver's scalar bounds exactly, the case
    where the supply and the current window do not meet included."""
    params = [BikeParameters(), BikeParameters(), BikeParameters(a=1.5), BikeParameters(R=0.3)]
    limits = [None, 20.0, 1.0, 10.0]
    supplies = [15.0, None, 15.0, 12.0]
    drives = [Drive.of(p, s, i) for p, s, i in zip(params, supplies, limits, strict=True)]
    bank = DriveBank(drives)
    assert bank.current_limited
    rng = np.random.default_rng(1)
    for speeds in [*rng.normal(0.0, 300.0, (50, 4)).tolist(), [900.0, -900.0, 500.0, -700.0]]:
        lo, hi = bank.bounds(np.array(speeds))
        for i, (drive, speed) in enumerate(zip(drives, speeds, strict=True)):
            assert (lo[i], hi[i]) == drive.bounds(speed)
            emf = params[i].a * math.sqrt(params[i].Km * params[i].Ke) * speed
            limit = limits[i]
            assert drive.bounds(speed) == voltage_bounds(supplies[i], limit, emf, params[i].R)
    assert DriveBank(drives[:1]).supply_bounds()[1].tolist() == [15.0]
    assert not DriveBank(drives[:1]).current_limited


def test_the_drive_current_energy_and_speed_limit() -> None:
    p = BikeParameters(a=2.0, R=0.5)
    drive = Drive.of(p, 12.0, None)
    K = math.sqrt(p.Km * p.Ke)
    volts, speed = np.array([1.0, 2.0, -3.0]), np.array([10.0, 20.0, 30.0])
    np.testing.assert_allclose(drive.current_a(volts, speed), (volts - 2 * K * speed) / 0.5)
    expected = (1.0 * (1.0 - 2 * K * 15.0) + 2.0 * (2.0 - 2 * K * 25.0)) / 0.5 * 0.001
    assert drive.energy_j(volts, speed, 0.001) == pytest.approx(expected, rel=1e-14)
    assert drive.energy_j(volts[:1], speed[:1], 0.001) == 0.0
    assert drive.speed_limit_rad_s == pytest.approx(12.0 / (2 * K), rel=1e-15)
    assert Drive.of(p, None, None).speed_limit_rad_s == math.inf
