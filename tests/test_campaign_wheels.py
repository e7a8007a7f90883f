"""Campaigns on the bicycle on its wheels (issue 12: "campaigns work with both" models).

The batched kernel runs several wheels bicycles in one MjModel; each must give what it gives alone
(the bicycles share a floor but their tyres touch only the floor), and a campaign file whose base
scenario is a wheels scenario runs through the same command as a hinge one.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.sim.scenario import load_scenario, scenarios_dir


def _short_wheels_config():
    sc = load_scenario("wheels_rolling_push")
    assert sc.config.loop.model == "wheels"
    return sc, replace(sc.config, duration_s=1.5, settle_hold_s=0.2)


def test_a_batch_of_wheels_bicycles_equals_each_alone() -> None:
    sc, config = _short_wheels_config()
    dpp4 = controllers.load("paper_dpp4")
    base = sc.params or BikeParameters()
    params = [replace(base, m1=base.m1 * f) for f in (0.9, 1.1)]
    batch = simulate_batch([config, config], dpp4, name="paper_dpp4", params=params)
    for p, got in zip(params, batch, strict=True):
        alone = simulate(config, dpp4, name="paper_dpp4", params=p)
        assert got.outcome == alone.outcome
        np.testing.assert_allclose(got.tilt_rad, alone.tilt_rad, rtol=0, atol=1e-12)
    # the two masses give two different runs (the batch does not copy one bicycle)
    assert np.max(np.abs(batch[0].tilt_rad - batch[1].tilt_rad)) > 1e-6


def test_campaign_command_on_a_wheels_scenario(tmp_path: Path, capsys) -> None:
    path = tmp_path / "wheels.toml"
    path.write_text(
        f"""[campaign]
name = "wheels_try"
scenario = "{scenarios_dir() / "wheels_rolling_push.toml"}"
controllers = ["paper_dpp4"]
samples = 2
sampler = "random"
seed = 1
batch_size = 2

[distributions]
"bike.m1" = {{ dist = "uniform", low = 9.0, high = 11.0 }}
"simulation.duration_s" = {{ dist = "choice", values = [1.5] }}
"simulation.settle_hold_s" = {{ dist = "choice", values = [0.2] }}
""",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--workers", "1", "--json"]) == 0
    json.loads(capsys.readouterr().out)
    import pyarrow.parquet as pq

    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(rows) == 2 and {r["outcome"] for r in rows} <= {"balanced", "upright", "fell"}
    assert rows[0]["bike.m1"] != rows[1]["bike.m1"]
