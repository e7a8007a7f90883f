"""Campaigns on an identified bicycle: ``--params`` (the nominal bicycle) and
``[uncertain] from_params`` (the uncertain parameters from the file's 95 % intervals)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from sbtwb_sim import controllers
from sbtwb_sim.campaign.runner import run_campaign
from sbtwb_sim.campaign.sampling import draw
from sbtwb_sim.campaign.spec import load_campaign, with_params_file
from sbtwb_sim.cli import main
from sbtwb_sim.loop import simulate
from sbtwb_sim.plant import BikeParameters

BASE = """\
[scenario]
controllers = ["paper_dpp4"]
[simulation]
duration_s = 0.3
supply_v = 15.0
settle_hold_s = 0.1
[[push]]
time_s = 0.05
force_n = 6.0
duration_s = 0.1
height_m = 0.4
"""
HEAD = """\
[campaign]
scenario = "base.toml"
samples = {samples}
sampler = "{sampler}"
seed = 7
worst = 0
"""
# What 'sbtwb identify' writes (ident/output.py): [bike], [intervals] of the bike keys it moved
# (friction's may reach below zero), and tables a campaign does not read.
PARAMS = """\
[bike]
m1 = 13.0
h1 = 0.16
[intervals]
m1 = [12.0, 14.0]
h1 = [0.15, 0.17]
I2 = [0.002, 0.002]
b_v = [-0.001, 0.003]
[sensors]
gyro_bias_rad_s = 0.0
"""
IN_BOX = {"bike.m1": (12.0, 14.0), "bike.h1": (0.15, 0.17)}


def _files(tmp_path: Path, campaign: str, params: str = PARAMS, **head: object) -> Path:
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "params.toml").write_text(params)
    fields = {"samples": 16, "sampler": "sobol", **head}
    path = tmp_path / "c.toml"
    path.write_text(HEAD.format(**fields) + campaign)
    return path


FROM = '[uncertain]\nfrom_params = "params.toml"\n'


def test_samples_lie_in_the_intervals_and_friction_is_not_sampled(tmp_path) -> None:
    samples = draw(load_campaign(_files(tmp_path, FROM)))
    # the degenerate I2 and friction's b_v (not in eq. (5)) are not sampled
    assert list(samples.values) == list(IN_BOX)
    for key, (lo, hi) in IN_BOX.items():
        assert all(lo <= v <= hi for v in samples.values[key]), key
        assert max(samples.values[key]) - min(samples.values[key]) > 0.8 * (hi - lo)
    assert [p.m1 for p in samples.params] == samples.values["bike.m1"]
    default = BikeParameters()
    assert all(p.b_v == default.b_v and p.I2 == default.I2 for p in samples.params)


def test_samples_are_uniform_over_the_interval(tmp_path) -> None:
    path = _files(tmp_path, FROM, samples=200, sampler="random")
    m1 = np.array(draw(load_campaign(path)).values["bike.m1"])
    # Kolmogorov-Smirnov against U(12, 14); the mean within 4 standard errors of 13
    assert stats.kstest(m1, stats.uniform(loc=12.0, scale=2.0).cdf).pvalue > 1e-3
    assert abs(m1.mean() - 13.0) < 4.0 * (2.0 / np.sqrt(12.0)) / np.sqrt(len(m1))


def test_a_distribution_of_the_file_keeps_its_own_choice(tmp_path) -> None:
    own = '[distributions]\n"bike.m1" = { dist = "uniform", low = 9.0, high = 9.5 }\n'
    samples = draw(load_campaign(_files(tmp_path, own + FROM)))
    assert list(samples.values) == ["bike.m1", "bike.h1"]
    assert all(9.0 <= v <= 9.5 for v in samples.values["bike.m1"])


PUSH = '[distributions]\n"push.0.force_n" = { dist = "uniform", low = 5.0, high = 7.0 }\n'


def test_params_is_the_nominal_bicycle_and_changes_the_runs(tmp_path) -> None:
    path = _files(tmp_path, PUSH, samples=2)
    plain = load_campaign(path)
    heavy = with_params_file(plain, tmp_path / "params.toml")
    drawn = draw(heavy)
    assert all(p.m1 == 13.0 and p.h1 == 0.16 for p in drawn.params)
    assert all(p.m1 == BikeParameters().m1 for p in draw(plain).params)
    a = run_campaign(plain, tmp_path / "a", workers=1).table.to_pylist()
    b = run_campaign(heavy, tmp_path / "b", workers=1).table.to_pylist()
    assert all(y["max_abs_tilt_deg"] != x["max_abs_tilt_deg"] for x, y in zip(a, b, strict=True))
    # and its rows are the runs of the identified bicycle, as 'sbtwb run --params' makes them
    result = simulate(
        drawn.configs[1], controllers.load("paper_dpp4"), name="paper_dpp4", params=drawn.params[1]
    )
    assert b[1]["max_abs_tilt_deg"] == result.summary()["max_abs_tilt_deg"]


def test_base_scenario_bike_keys_still_override_params(tmp_path) -> None:
    path = _files(tmp_path, PUSH, samples=2)
    (tmp_path / "base.toml").write_text(BASE + "[bike]\nm1 = 11.0\n")
    drawn = draw(with_params_file(load_campaign(path), tmp_path / "params.toml"))
    assert all(p.m1 == 11.0 and p.h1 == 0.16 for p in drawn.params)


def _one_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in lines[0], lines
    return lines[0]


# (the params file, the campaign's [uncertain], the words the one line must hold)
BAD = [
    ("[bike]\nm1 = 13.0\n", FROM, ["params.toml", "intervals", "missing"]),
    (
        PARAMS + "",
        FROM.replace("params.toml", "nope.toml"),
        ["c.toml", "from_params", "'nope.toml'"],
    ),
    (
        PARAMS.replace("[intervals]\n", "[intervals]\nm9 = [1.0, 2.0]\n"),
        FROM,
        ["params.toml", "intervals.m9", "[1.0, 2.0]", "unknown parameter"],
    ),
    (
        PARAMS.replace("m1 = [12.0, 14.0]", "m1 = [14.0, 12.0]"),
        FROM,
        ["params.toml", "intervals.m1", "[14.0, 12.0]"],
    ),
    (PARAMS, FROM + "colour = 1\n", ["c.toml", "uncertain.colour", "1"]),
    (PARAMS, "[uncertain]\n", ["c.toml", "uncertain.from_params", "missing"]),
]


@pytest.mark.parametrize("params, uncertain, words", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_intervals_exit_2_with_one_line(tmp_path, capsys, params, uncertain, words) -> None:
    path = _files(tmp_path, uncertain, params=params)
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    line = _one_line(capsys)
    assert all(w in line for w in words), line
    assert not (tmp_path / "out").exists()


def test_missing_params_file_exits_2_naming_the_option(tmp_path, capsys) -> None:
    path = _files(tmp_path, PUSH)
    argv = ["campaign", str(path), "--out", str(tmp_path / "out"), "--params", "nope.toml"]
    assert main(argv) == 2
    line = _one_line(capsys)
    assert "--params" in line and "'nope.toml'" in line and "no such file" in line


def test_bad_params_file_exits_2_naming_its_key(tmp_path, capsys) -> None:
    path = _files(tmp_path, PUSH, params="[bike]\nm1 = -1.0\n")
    argv = ["campaign", str(path), "--out", str(tmp_path / "out"), "--params"]
    assert main([*argv, str(tmp_path / "params.toml")]) == 2
    line = _one_line(capsys)
    assert "params.toml" in line and "m1" in line and "-1.0" in line
