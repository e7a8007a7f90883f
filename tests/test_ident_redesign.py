"""Redesign on the identified model: ``sbtwb design`` on the parameters identified from a hidden
bicycle's log gives a controller that, on the true hidden bicycle, captures at least 97 % of that
bicycle's own physical bound (slow: one 30 s log, one identification, one design search, one
capture search)."""

from __future__ import annotations

import dataclasses
import json
import time

import pytest
from ident_truth import hidden_bike, truth_combinations, truth_log

from sbtwb_sim.cli import main
from sbtwb_sim.design.bounds import linear_capture_bound_deg
from sbtwb_sim.ident.fit import identify
from sbtwb_sim.ident.output import write_params
from sbtwb_sim.plant import BikeParameters, save_parameters
from sbtwb_sim.settings import SUPPLY_V

pytestmark = pytest.mark.slow

# A hidden bicycle far from Table I (K -25 %, R +22 %): its linear capture bound at 15 V is the
# smallest of seeds 0..29, and the first experiment's square wave lost it at the first switch
# (the shipped experiment ramps the lean: docs/identify.md).
SEED = 24


def _timed(times: dict[str, float], key: str, start: float) -> float:
    now = time.perf_counter()
    times[key] = round(now - start, 1)
    return now


def test_redesign_on_identified_parameters_captures_97_percent_of_the_true_bound(tmp_path, capsys):
    bike, prior, times = hidden_bike(SEED), BikeParameters(), {}
    start = time.perf_counter()
    log_path = tmp_path / "run.csv"
    log, outcome = truth_log(bike, log_path)
    assert outcome != "fell"
    start = _timed(times, "log_s", start)
    result = identify(dataclasses.replace(log, current_a=None), prior, quiet=True)
    identified = tmp_path / "identified.toml"
    write_params(result, prior, str(log_path), identified)
    start = _timed(times, "identify_s", start)
    controller = tmp_path / "redesigned.toml"
    args = ["design", "lqg_15v", "--params", str(identified), "--out", str(controller), "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    start = _timed(times, "design_s", start)
    hidden = tmp_path / "hidden.toml"
    save_parameters(bike, hidden)
    assert main(["capture", str(controller), "--params", str(hidden), "--json"]) == 0
    captured = json.loads(capsys.readouterr().out)["capture_angle_deg"]
    _timed(times, "capture_s", start)
    bound = linear_capture_bound_deg(bike, SUPPLY_V)  # design's bound, for the true bicycle
    figures = {
        "capture_deg": captured,
        "true_bound_deg": bound,
        "identified_bound_deg": report["bounds"]["linear_capture_bound_deg"],
        "ratio": captured / bound,
        "weights": report["weights"],
        "combos_identified_over_true": {
            k: result.combos[k] / v
            for k, v in truth_combinations(bike).items()
            if v and k in result.combos
        },
        **times,
    }
    with capsys.disabled():
        print(f"\nredesign on hidden bike {SEED}: {json.dumps(figures)}")
    assert captured >= 0.97 * bound, figures
