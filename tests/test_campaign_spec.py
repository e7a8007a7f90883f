"""Campaign files, sampling and the report's statistics (no simulation)."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from sbtwb_sim.campaign.sampling import _Builder, draw, unit_points
from sbtwb_sim.campaign.spec import available, load_campaign
from sbtwb_sim.campaign.stats import importance, quantiles, wilson_interval
from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError

BASE = """\
[scenario]
controllers = ["paper_dpp4"]
[simulation]
duration_s = 2.0
[[push]]
time_s = 0.5
force_n = 1.0
duration_s = 0.1
height_m = 0.4
[[load]]
mass_kg = 1.0
height_m = 0.4
add_s = 0.0
"""
HEAD = '[campaign]\nscenario = "base.toml"\nsamples = 8\n'


def _write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


# (campaign text, the key the error must name, the value it must show or None)
BAD: list[tuple[str, str, str | None]] = [
    ("[distributions]\n", "campaign", None),
    ("[campaign]\nsamples = 8\n", "campaign.scenario", None),
    ('[campaign]\nscenario = "base.toml"\n', "campaign.samples", None),
    ('[campaign]\nscenario = "nope.toml"\nsamples = 8\n', "campaign.scenario", "'nope.toml'"),
    ('[campaign]\nscenario = "no_such_scenario"\nsamples = 8\n', "campaign.scenario", None),
    (HEAD + "colour = 1\n", "campaign.colour", "1"),
    (HEAD.replace("8", "0"), "campaign.samples", "0"),
    (HEAD.replace("8", "8.5"), "campaign.samples", "8.5"),
    (HEAD + 'sampler = "halton"\n', "campaign.sampler", "'halton'"),
    (HEAD + "seed = -1\n", "campaign.seed", "-1"),
    (HEAD + "batch_size = 0\n", "campaign.batch_size", "0"),
    (HEAD + 'controllers = ["paper_nope"]\n', "campaign.controllers.0", "'paper_nope'"),
    (HEAD + "controllers = []\n", "campaign.controllers", "[]"),
    (HEAD + "[extra]\n", "extra", None),
    (
        HEAD + '[distributions]\n"bike.m9" = { dist = "uniform", low = 1, high = 2 }\n',
        "distributions.bike.m9",
        "'bike.m9'",
    ),
    (
        HEAD + '[distributions]\n"simulation.speed" = { dist = "uniform", low = 1, high = 2 }\n',
        "distributions.simulation.speed",
        "'simulation.speed'",
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "beta", low = 1, high = 2 }\n',
        "distributions.bike.m1.dist",
        "'beta'",
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "uniform", low = 2, high = 1 }\n',
        "distributions.bike.m1.high",
        "1",
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "uniform", low = 1 }\n',
        "distributions.bike.m1.high",
        None,
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "uniform", low = 1, high = 2, std = 1 }\n',
        "distributions.bike.m1.std",
        "1",
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "uniform", low = "a", high = 2 }\n',
        "distributions.bike.m1.low",
        "'a'",
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "normal", mean = 1, std = 0, '
        "low = 0.5, high = 2 }\n",
        "distributions.bike.m1.std",
        "0",
    ),
    (
        HEAD + '[distributions]\n"bike.I1" = { dist = "loguniform", low = 0, high = 2 }\n',
        "distributions.bike.I1.low",
        "0",
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "uniform", low = -1, high = 2 }\n',
        "distributions.bike.m1.low",
        "-1.0",
    ),
    (
        HEAD + '[distributions]\n"simulation.seed" = { dist = "uniform", low = 1, high = 2 }\n',
        "distributions.simulation.seed.dist",
        "'uniform'",
    ),
    (
        HEAD + '[distributions]\n"bike.m1" = { dist = "seed" }\n',
        "distributions.bike.m1.dist",
        "'seed'",
    ),
    (
        HEAD + '[distributions]\n"sensor.model" = { dist = "choice", values = [] }\n',
        "distributions.sensor.model.values",
        "[]",
    ),
    (
        HEAD
        + '[distributions]\n"sensor.model" = { dist = "choice", values = ["ideal", "lidar"] }\n',
        "distributions.sensor.model.values.1",
        "'lidar'",
    ),
    (
        HEAD + '[distributions]\n"sensor.model" = { dist = "choice", values = ["imu"], '
        "weights = [1, 2] }\n",
        "distributions.sensor.model.weights",
        "[1, 2]",
    ),
    (
        HEAD + '[distributions]\n"push.0.time_s" = { dist = "uniform", low = 1, high = 3 }\n',
        "distributions.push.0.time_s.high",
        "3.0",
    ),
    (
        HEAD + '[distributions]\n"push.1.force_n" = { dist = "uniform", low = 1, high = 3 }\n',
        "distributions.push.1.force_n",
        None,
    ),
    (
        HEAD + '[distributions]\n"wind.0.force_n" = { dist = "uniform", low = 1, high = 3 }\n',
        "distributions.wind.0.force_n",
        None,
    ),
    (
        HEAD + '[distributions]\n"load.0.mass_kg" = { dist = "uniform", low = 0, high = 3 }\n',
        "distributions.load.0.mass_kg.low",
        "0.0",
    ),
]


@pytest.mark.parametrize(("text", "key", "value"), BAD)
def test_bad_campaign_file_is_one_line_naming_file_key_value(tmp_path, text, key, value) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as info:
        draw(load_campaign(path))
    line = info.value.one_line()
    assert "\n" not in line
    assert key in line
    if value is not None:
        assert f"= {value}" in line


def test_bad_file_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys) -> None:
    path = _write(
        tmp_path, HEAD + '[distributions]\n"bike.m1" = { dist = "uniform", low = 2, high = 1 }\n'
    )
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "distributions.bike.m1.high = 1" in err[0]
    assert not out.exists()


def test_a_sample_that_makes_an_invalid_scenario_is_refused(tmp_path) -> None:
    # Each bound alone is valid, but a payload removed before it is put on is not.
    base = BASE.replace("add_s = 0.0", "add_s = 0.5\nremove_s = 1.0")
    (tmp_path / "base.toml").write_text(base)
    path = tmp_path / "c.toml"
    path.write_text(
        HEAD
        + '[distributions]\n"load.0.add_s" = { dist = "uniform", low = 0.0, high = 0.9 }\n'
        + '"load.0.remove_s" = { dist = "uniform", low = 0.6, high = 1.5 }\n'
    )
    with pytest.raises(InputError, match=r"load\.0\.remove_s = .*sample \d+"):
        draw(load_campaign(path), 64)


def test_shipped_campaigns_parse_and_draw() -> None:
    assert "paper_uncertainty" in available()
    campaign = load_campaign("paper_uncertainty")
    samples = draw(campaign, 64)
    assert len(samples) == 64
    assert {c.name for c in campaign.controllers} >= {"paper_dpp4", "paper_r15"}


def _campaign_with(tmp_path: Path, dists: str, sampler: str = "sobol", seed: int = 3):
    return load_campaign(
        _write(tmp_path, HEAD + f'sampler = "{sampler}"\nseed = {seed}\n[distributions]\n' + dists)
    )


def test_sample_values_reach_the_configuration_and_the_bicycle(tmp_path) -> None:
    campaign = _campaign_with(
        tmp_path,
        '"bike.m1" = { dist = "uniform", low = 9, high = 11 }\n'
        '"push.0.force_n" = { dist = "uniform", low = -2, high = 2 }\n'
        '[distributions.load.0]\nheight_m = { dist = "uniform", low = 0.2, high = 0.6 }\n',
    )
    s = draw(campaign, 16)
    assert campaign.keys == ("bike.m1", "push.0.force_n", "load.0.height_m")
    for i in range(16):
        assert s.params[i].m1 == s.values["bike.m1"][i]
        assert s.configs[i].pushes[0].force_n == s.values["push.0.force_n"][i]
        assert s.configs[i].loads[0].height_m == s.values["load.0.height_m"][i]
        assert s.configs[i].pushes[0].time_s == 0.5  # untouched keys keep the base's value
    assert len(set(s.values["bike.m1"])) == 16


def test_building_a_sample_leaves_the_base_document_unchanged(tmp_path) -> None:
    """Samples are built on shallow copies of the base scenario's tables (copy on write)."""
    campaign = _campaign_with(
        tmp_path,
        '"push.0.force_n" = { dist = "uniform", low = -2, high = 2 }\n'
        '[distributions.load.0]\nheight_m = { dist = "uniform", low = 0.2, high = 0.6 }\n',
    )
    builder = _Builder(campaign)
    before = copy.deepcopy(builder.tables)
    configs = [
        builder.build({"push.0.force_n": float(i), "load.0.height_m": 0.2 + 0.1 * i})[0]
        for i in range(3)
    ]
    assert builder.tables == before
    assert [c.pushes[0].force_n for c in configs] == [0.0, 1.0, 2.0]
    assert [c.loads[0].height_m for c in configs] == [0.2, 0.30000000000000004, 0.4]


def test_distributions_have_the_right_laws(tmp_path) -> None:
    # Independent references: closed-form moments and CDFs (not this code's mapping).
    campaign = _campaign_with(
        tmp_path,
        '"bike.m1" = { dist = "uniform", low = 9, high = 11 }\n'
        '"bike.I1" = { dist = "loguniform", low = 0.1, high = 0.4 }\n'
        '"bike.h1" = { dist = "normal", mean = 0.15, std = 0.02, low = 0.14, high = 0.2 }\n'
        '"sensor.encoder_ppr" = { dist = "choice", values = [100, 400], weights = [3, 1] }\n'
        '"simulation.seed" = { dist = "seed" }\n',
        sampler="random",
    )
    n = 4000
    s = draw(campaign, n)
    m1 = np.array(s.values["bike.m1"])
    assert m1.min() >= 9 and m1.max() <= 11
    assert stats.kstest(m1, lambda x: (x - 9) / 2).pvalue > 1e-3
    i1 = np.log(np.array(s.values["bike.I1"]))
    assert stats.kstest(i1, lambda x: (x - math.log(0.1)) / math.log(4)).pvalue > 1e-3
    h1 = np.array(s.values["bike.h1"])
    assert h1.min() >= 0.14 and h1.max() <= 0.2
    a, b = (0.14 - 0.15) / 0.02, (0.2 - 0.15) / 0.02
    phi = lambda z: math.exp(-z * z / 2) / math.sqrt(2 * math.pi)  # noqa: E731
    big_phi = lambda z: 0.5 * (1 + math.erf(z / math.sqrt(2)))  # noqa: E731
    mean = 0.15 + 0.02 * (phi(a) - phi(b)) / (big_phi(b) - big_phi(a))
    assert abs(h1.mean() - mean) < 4 * h1.std() / math.sqrt(n)
    ppr = s.values["sensor.encoder_ppr"]
    share = ppr.count(100) / n
    assert abs(share - 0.75) < 4 * math.sqrt(0.75 * 0.25 / n)
    assert all(isinstance(v, int) for v in ppr)
    seeds = s.values["simulation.seed"]
    assert len(set(seeds)) == n and all(0 <= x < 2**63 for x in seeds)
    assert [c.seed for c in s.configs] == seeds


@pytest.mark.parametrize("sampler", ["sobol", "lhs", "random"])
def test_samplers_are_deterministic_and_fill_the_cube(sampler) -> None:
    a = unit_points(sampler, 256, 3, 7)
    assert np.array_equal(a, unit_points(sampler, 256, 3, 7))
    assert not np.array_equal(a, unit_points(sampler, 256, 3, 8))
    assert a.min() >= 0 and a.max() < 1
    if sampler == "lhs":  # one point in each of the n strata of every dimension
        for j in range(3):
            assert sorted(np.floor(a[:, j] * 256).astype(int)) == list(range(256))
    if sampler == "sobol":  # a scrambled (0, m, d)-net: each of 8 strata holds 32 points
        for j in range(3):
            assert np.bincount(np.floor(a[:, j] * 8).astype(int)).tolist() == [32] * 8


# Newcombe, R. G. (1998), "Two-sided confidence intervals for the single proportion: comparison
# of seven methods", Statistics in Medicine 17, 857-872, Table II, method 3 (Wilson score,
# without continuity correction).
NEWCOMBE = [
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
]


@pytest.mark.parametrize(("k", "n", "low", "high"), NEWCOMBE)
def test_wilson_interval_matches_newcombe(k, n, low, high) -> None:
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=6e-5)
    assert hi == pytest.approx(high, abs=6e-5)


@pytest.mark.parametrize(("k", "n"), [(0, 1), (1, 1), (3, 10), (50, 100), (999, 1000), (7, 10000)])
def test_wilson_interval_matches_scipy(k, n) -> None:
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_quantiles_skip_missing_values() -> None:
    q = quantiles([None, 1.0, 2.0, 3.0, 4.0, 5.0, None])
    assert q["count"] == 5 and q["q50"] == 3.0 and q["q25"] == 2.0
    assert quantiles([None])["q50"] is None


def test_importance_ranks_the_parameter_that_decides() -> None:
    rng = np.random.default_rng(0)
    x = rng.random(400)
    noise = rng.random(400)
    outcomes = ["fell" if v > 0.7 else "balanced" for v in x]
    ranking = importance(
        {"noise": noise.tolist(), "x": x.tolist(), "const": [1.0] * 400},
        outcomes,
        [0.0] * 400,
    )
    assert ranking["target"] == "failure"
    keys = [r["key"] for r in ranking["ranking"]]
    assert keys[0] == "x" and ranking["ranking"][0]["rho"] > 0.6
    assert keys[-1] == "const" and ranking["ranking"][-1]["rho"] is None
    # A push of either sign: the size decides, seen as the distance from the median.
    sym = ["fell" if abs(v - 0.5) > 0.3 else "balanced" for v in x]
    ranking = importance({"noise": noise.tolist(), "x": x.tolist()}, sym, [0.0] * 400)
    top = ranking["ranking"][0]
    assert top["key"] == "x" and top["form"] == "distance_from_median" and top["rho"] > 0.6
    # No failure at all: the max tilt is the target.
    tilt = (2 - x).tolist()
    ranking = importance({"x": x.tolist()}, ["balanced"] * 400, tilt)
    assert ranking["target"] == "max_abs_tilt_deg"
    assert ranking["ranking"][0]["rho"] == pytest.approx(-1.0)


def test_a_scenario_file_given_as_a_campaign_is_one_short_line(tmp_path, capsys) -> None:
    from sbtwb_sim.paths import scenarios_dir

    path = scenarios_dir() / "push.toml"
    with pytest.raises(InputError) as info:
        load_campaign(path)
    line = info.value.one_line()
    assert line.startswith(f"{path}: is a scenario file, not a campaign file")
    assert "Lateral push" not in line and "\n" not in line  # not the document's content
    out = tmp_path / "c"
    assert main(["campaign", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a scenario file" in err[0] and "Lateral push" not in err[0]
    assert not out.exists()


def test_an_unknown_table_is_named_not_spelt_out(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('[campaign]\nscenario = "push"\n[extra]\nlong = "x"\n', encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_campaign(path)
    line = info.value.one_line()
    assert f"{path}: [extra]: unknown table" in line and "long" not in line


def test_a_table_value_is_shown_as_braces() -> None:
    assert InputError("bad", file="f", key="k", value={"a": 1}).one_line() == "f: k = {...}: bad"
