"""Recordings of real simulations (short ones): the file holds what the simulation computed.

The scenario is half a second long, with a push and a payload, two controllers; the command line
is exercised end to end, including an unwritable path and a Ctrl-C in the middle of the second
run (simulated by a progress callback that raises KeyboardInterrupt, as the terminal would).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from sbtwb_sim import __version__, cli, controllers, loop
from sbtwb_sim.physics.hinge import load_model
from sbtwb_sim.recording import Entities, readback, write_recording
from sbtwb_sim.sim.scenario import parse_scenario

SCENARIO = """\
# Half a second with a push and a payload: short enough for the test suite.
[scenario]
name = "short_push"
description = "test scenario"
controllers = ["paper_dpp4", "paper_r15"]

[simulation]
duration_s = 0.5
theta0_deg = 1.0

[[push]]
time_s = 0.1
force_n = 5.0
duration_s = 0.05
height_m = 0.4

[[load]]
mass_kg = 1.0
height_m = 0.3
add_s = 0.2
remove_s = 0.4
"""


# every test of this module runs with Rerun in strict mode (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("rerun_strict")


@pytest.fixture(scope="module")
def scenario():
    return parse_scenario(tomllib.loads(SCENARIO), text=SCENARIO, default_name="short_push")


@pytest.fixture(scope="module")
def simulated(scenario, tmp_path_factory):
    systems = [controllers.load(name) for name in scenario.controllers]
    runs = [
        loop.simulate(scenario.config, system, name=name)
        for name, system in zip(scenario.controllers, systems, strict=True)
    ]
    path = tmp_path_factory.mktemp("sim") / "short.rrd"
    write_recording(path, scenario, runs, model=load_model(), controllers=systems)
    return runs, readback.load(path)


def test_tilt_equals_the_simulation(simulated):
    runs, rec = simulated
    for run in runs:
        assert len(run.time_s) == 501
        t, deg = readback.scalars(rec, f"{Entities.TILT}/{run.controller}")
        assert len(t) == len(deg) == len(run.time_s)
        np.testing.assert_allclose(t, run.time_s, rtol=0, atol=2e-9)
        np.testing.assert_allclose(np.radians(deg), run.tilt_rad, rtol=0, atol=1e-9)


def test_frame_and_flywheel_posed_at_every_step(simulated):
    runs, rec = simulated
    for run in runs:
        for body in ("frame", "flywheel"):
            i = run.body_names.index(body)
            path = f"/world/{run.controller}/{body}"
            t, trans = readback.component(rec, path, "Transform3D:translation")
            t_q, quats = readback.component(rec, path, "Transform3D:quaternion")
            assert len(t) == len(t_q) == len(run.time_s)
            np.testing.assert_allclose(t_q, run.time_s, rtol=0, atol=2e-9)
            np.testing.assert_allclose(np.array(trans)[:, 0], run.body_pos_m[:, i], atol=1e-6)
            xyzw = np.array(quats)[:, 0]
            np.testing.assert_allclose(xyzw[:, 3], run.body_quat_wxyz[:, i, 0], atol=1e-6)


def test_entities_blueprint_and_properties(simulated, scenario):
    runs, rec = simulated
    paths = readback.entity_paths(rec)
    for run in runs:
        label = run.controller
        for path in (
            f"{Entities.TILT}/{label}",
            f"{Entities.TILT_RATE}/{label}",
            f"{Entities.VOLTAGE}/{label}/commanded",
            f"{Entities.VOLTAGE}/{label}/applied",
            f"{Entities.WHEEL_SPEED}/{label}",
            f"{Entities.CURRENT}/{label}",
            f"{Entities.DISTURBANCE_FORCE}/{label}",
            f"{Entities.DISTURBANCE_TORQUE}/{label}",
            f"/events/{label}",
            f"/world/{label}/frame/disturbance",
            f"/world/{label}/frame/payload",
            f"{Entities.CONTROLLERS}/{label}",
        ):
            assert path in paths, path
        _, order = readback.component(
            rec, f"{Entities.CONTROLLERS}/{label}", "order", timeline=None
        )
        assert order == [[run.controller_order]]
        t, texts = readback.component(rec, f"/events/{label}", "TextLog:text")
        kinds = [row[0][1:].split("]")[0] for row in texts]
        assert kinds[:3] == ["push", "load_on", "load_off"]
        assert kinds[-1] == "outcome"
        np.testing.assert_allclose(t[:3], [0.1, 0.2, 0.4], atol=1e-6)
    _, text = readback.component(rec, Entities.SCENARIO, "TextDocument:text", timeline=None)
    assert scenario.text in text[0][0]
    _, version = readback.component(rec, Entities.VERSION, "sbtwb_sim", timeline=None)
    assert version == [[__version__]]
    assert rec.blueprint_chunks


def test_cli_writes_a_recording(tmp_path, capsys):
    scenario_file = tmp_path / "short.toml"
    scenario_file.write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "cli.rrd"
    code = cli.main(["run", str(scenario_file), "--controller", "paper_dpp4", "--rrd", str(out)])
    assert code == 0
    rec = readback.load(out)
    t, _ = readback.scalars(rec, f"{Entities.TILT}/paper_dpp4")
    assert len(t) == 501
    _, text = readback.component(rec, Entities.SCENARIO, "TextDocument:text", timeline=None)
    assert "short_push" in text[0][0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cli.rrd", "short.toml"]


def test_cli_unwritable_path_fails_before_simulating(tmp_path, capsys):
    scenario_file = tmp_path / "short.toml"
    scenario_file.write_text(SCENARIO, encoding="utf-8")
    code = cli.main(["run", str(scenario_file), "--rrd", str(tmp_path / "no" / "x.rrd")])
    err = capsys.readouterr().err
    assert code == 2
    assert "--rrd" in err and "does not exist" in err
    assert "[1/" not in err  # no run started


def test_cli_ctrl_c_keeps_the_runs_so_far(tmp_path, monkeypatch, capsys):
    scenario_file = tmp_path / "short.toml"
    scenario_file.write_text(SCENARIO, encoding="utf-8")
    real = loop.simulate
    calls = []

    def interrupted_second_run(*args, **kwargs):
        calls.append(kwargs.get("name"))
        if len(calls) == 2:

            def stop_half_way(fraction: float) -> None:
                if fraction >= 0.5:
                    raise KeyboardInterrupt

            kwargs["progress"] = stop_half_way
        return real(*args, **kwargs)

    monkeypatch.setattr(loop, "simulate", interrupted_second_run)
    out = tmp_path / "stopped.rrd"
    code = cli.main(["run", str(scenario_file), "--rrd", str(out)])
    assert code == 130
    rec = readback.load(out)
    t_full, _ = readback.scalars(rec, f"{Entities.TILT}/paper_dpp4")
    t_part, _ = readback.scalars(rec, f"{Entities.TILT}/paper_r15")
    assert len(t_full) == 501
    assert 200 < len(t_part) < 501
    _, texts = readback.component(rec, "/events/paper_r15", "TextLog:text")
    assert texts[-1][0].startswith("[interrupted]")
    _, part_pose = readback.component(rec, "/world/paper_r15/flywheel", "Transform3D:quaternion")
    assert len(part_pose) == len(t_part)
