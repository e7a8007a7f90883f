"""Identification on known truth: hidden bicycles, their simulated logs, the fit (slow)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from ident_truth import hidden_bike, truth_combinations, truth_log

from sbtwb_sim.ident.fit import identify
from sbtwb_sim.plant import BikeParameters

pytestmark = pytest.mark.slow

IDENTIFIABLE = ("A21_1_s2", "B2_rad_s2_v", "A23_1_s", "inertia_ratio", "aK_v_s_rad")


def _bikes(count: int, tmp_path) -> list:
    """The first ``count`` hidden bicycles (seeds 0, 1, ...) with their logs; the experiment
    keeps every one of them up (the ramped lean reference: docs/identify.md)."""
    out = []
    for seed in range(count):
        bike = hidden_bike(seed)
        log, outcome = truth_log(bike, tmp_path / f"bike{seed}.csv")
        assert outcome != "fell", seed
        out.append((seed, bike, log))
    return out


def _check(result, bike) -> dict[str, tuple[bool, bool]]:
    """(within 3 %, the 95 % interval covers) of every identifiable combination, and whether
    the Coulomb friction's interval covers the truth (the hidden bicycles are frictionless, as
    Table I: its 3 % of zero is not a tolerance)."""
    truth = truth_combinations(bike)
    out = {}
    for key in IDENTIFIABLE:
        err = abs(result.combos[key] - truth[key])
        out[key] = (err <= 0.03 * abs(truth[key]), err <= result.combo_intervals[key])
    out["tau_c"] = (True, abs(result.values["tau_c"] - bike.tau_c) <= result.intervals["tau_c"])
    return out


def test_known_truth_one_bicycle_without_current(tmp_path):
    ((_, bike, log),) = _bikes(1, tmp_path)
    result = identify(dataclasses.replace(log, current_a=None), BikeParameters(), quiet=True)
    checks = _check(result, bike)
    assert all(within and covered for within, covered in checks.values()), checks
    assert result.fits, result.whiteness


def test_known_truth_twenty_bicycles(tmp_path):
    # the acceptance; about 10 min on two cores
    covered = {k: 0 for k in (*IDENTIFIABLE, "tau_c")}
    for _, bike, log in _bikes(20, tmp_path):
        result = identify(dataclasses.replace(log, current_a=None), BikeParameters(), quiet=True)
        for key, (within, cover) in _check(result, bike).items():
            assert within, (key, result.combos[key], truth_combinations(bike)[key])
            covered[key] += cover
    assert all(n >= 18 for n in covered.values()), covered


def test_with_current_every_parameter(tmp_path):
    ((_, bike, log),) = _bikes(1, tmp_path)
    result = identify(log, BikeParameters(), quiet=True)
    truth = {"R": bike.R, "I2": bike.I2, "A": bike.total_inertia, "B": bike.gravity_moment}
    for key, value in truth.items():
        assert abs(result.values[key] - value) <= 0.03 * value, (key, result.values[key], value)


def test_unmodelled_delay_is_flagged_and_found(tmp_path):
    bike = BikeParameters()
    log, _ = truth_log(bike, tmp_path / "delayed.csv", delay_samples=5)  # 5 ms at 1 kHz
    log = dataclasses.replace(log, current_a=None)
    held = identify(log, bike, delay_s=0.0, quiet=True)
    assert not held.fits, held.whiteness
    free = identify(log, bike, quiet=True)
    assert abs(free.values["delay"] - 0.005) <= 0.001, free.values["delay"]
    assert free.fits, free.whiteness


def test_cli_end_to_end_on_a_short_log(tmp_path, capsys):
    # run --log-csv on the identification scenario, shortened; identify; the file loads.
    import json

    from sbtwb_sim.cli import main
    from sbtwb_sim.plant import load_parameters

    scenario = tmp_path / "short.toml"
    text = (Path(__file__).parents[1] / "scenarios" / "identification.toml").read_text()
    scenario.write_text(
        text.replace("duration_s = 30.0", "duration_s = 4.0")
        .replace("lean_period_s = 10.0", "lean_period_s = 2.0")
        .replace("lean_ramp_s = 3.0", "lean_ramp_s = 0.5")
        .replace("start_s = 1.0", "start_s = 0.2")
    )
    log = tmp_path / "run.parquet"
    assert main(["run", str(scenario), "--log-csv", str(log)]) == 0
    capsys.readouterr()  # the run's table
    out = tmp_path / "params.toml"
    report = tmp_path / "report"
    assert main(["identify", str(log), "--out", str(out), "--report", str(report), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["combinations"]) >= set(IDENTIFIABLE)
    assert (
        abs(doc["combinations"]["A21_1_s2"] / truth_combinations(BikeParameters())["A21_1_s2"] - 1)
        < 0.03
    )
    load_parameters(out)
    assert {p.name for p in report.iterdir()} == {"signals.png", "parameters.md", "identify.rrd"}
