"""A ride's recording: the steer angle, the lean reference and the path on the ground."""

from __future__ import annotations

import math

import numpy as np

from sbtwb_sim import cli, controllers
from sbtwb_sim.loop import simulate
from sbtwb_sim.recording import Entities, readback
from sbtwb_sim.sim.scenario import load_scenario

SCENARIO = """
[scenario]
name = "short_turn"
controllers = ["paper_dpp4"]
[simulation]
model = "steer"
duration_s = 0.5
[wheels]
forward_speed_m_s = 2.0
[ride]
turn_radius_m = 5.0
turn_ramp_s = 0.3
"""


def test_the_recording_has_the_ride(tmp_path):
    scenario_file = tmp_path / "short_turn.toml"
    scenario_file.write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "ride.rrd"
    assert cli.main(["run", str(scenario_file), "--rrd", str(out)]) == 0
    run = simulate(
        load_scenario(scenario_file).config, controllers.load("paper_dpp4"), name="paper_dpp4"
    )
    rec = readback.load(out)
    paths = readback.entity_paths(rec)
    assert "/world/paper_dpp4/path" in paths
    t, steer = readback.scalars(rec, "/plots/steer_deg/paper_dpp4")
    assert len(t) == len(run.time_s)
    np.testing.assert_allclose(np.ravel(steer), np.degrees(run.steer_rad), atol=1e-9)
    _, ref = readback.scalars(rec, f"{Entities.TILT}/paper_dpp4/reference")
    # the turn's lean atan(v^2 / (g R)) once the 0.3 s ramp is over
    expected = math.degrees(math.atan(4.0 / (9.81 * 5.0)))
    np.testing.assert_allclose(np.ravel(ref)[-1], expected, rtol=1e-12)
    _, x = readback.scalars(rec, "/plots/path_m/paper_dpp4/x")
    frame = run.body_names.index("frame")
    np.testing.assert_allclose(np.ravel(x), run.body_pos_m[:, frame, 0], atol=1e-9)
