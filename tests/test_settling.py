"""The settling time counts from the last disturbance (scenarios/README.md, "Settling").

Expected values come from the rule as stated (t_s - t_d, t_d the last push, wind start or stop,
or payload change; 0 when the disturbance leaves theta in the band; from t = 0 without one) and
from the recorded tilt itself (t_s found here with numpy, not with the code under test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sbtwb_sim import controllers, loop
from sbtwb_sim.sim.scenario import load_scenario
from sbtwb_sim.task.judge import OutcomeRules, judge
from sbtwb_sim.task.result import Event
from sbtwb_sim.task.termination import RunEnd

RULES = OutcomeRules(fall_limit_deg=30.0, settle_band_deg=0.1, settle_hold_s=0.5)
T = np.arange(5001) * 1e-3  # 5 s at 1 kHz
BAND = math.radians(0.1)


def _judge(tilt: np.ndarray, scheduled: list[Event]):
    return judge(
        T,
        tilt,
        np.zeros_like(T),
        RunEnd(count=T.size, steps=T.size),
        RULES,
        period_s=1e-3,
        speed_limit_rad_s=math.inf,
        scheduled=scheduled,
        name="c",
        interrupted=False,
    )


def _out_of_band(start_s: float, stop_s: float) -> np.ndarray:
    """Inside the band except on [start_s, stop_s): there it is twice the band."""
    tilt = np.zeros_like(T)
    tilt[(T >= start_s - 1e-12) & (T < stop_s - 1e-12)] = 2 * BAND
    return tilt


def test_settling_counts_from_the_last_disturbance() -> None:
    # out of the band from the push at 2 s until 2.8 s: settled 0.8 s after the push
    v = _judge(_out_of_band(2.0, 2.8), [Event(0.5, "wind_on", ""), Event(2.0, "push", "")])
    assert v.outcome == "balanced"
    assert v.settling_time_s == pytest.approx(0.8, abs=1e-12)
    (settled,) = [e for e in v.events if e.kind == "settled"]
    assert settled.time_s == pytest.approx(2.8, abs=1e-12)  # the event stays at t_s itself
    assert settled.data["last_disturbance_s"] == 2.0


@pytest.mark.parametrize("kind", ["push", "wind_on", "wind_off", "load_on", "load_off"])
def test_every_disturbance_kind_restarts_the_count(kind: str) -> None:
    v = _judge(_out_of_band(3.0, 3.25), [Event(3.0, kind, "")])
    assert v.settling_time_s == pytest.approx(0.25, abs=1e-12)


def test_settling_is_zero_when_the_last_disturbance_leaves_theta_in_the_band() -> None:
    # the push at 2 s took theta out until 2.8 s; a load at 4 s does not take it out again
    v = _judge(_out_of_band(2.0, 2.8), [Event(2.0, "push", ""), Event(4.0, "load_on", "")])
    assert v.outcome == "balanced" and v.settling_time_s == 0.0


def test_settling_without_disturbance_counts_from_the_start() -> None:
    v = _judge(_out_of_band(0.0, 1.2), [])
    assert v.settling_time_s == pytest.approx(1.2, abs=1e-12)


def test_the_outcome_rules_are_unchanged_by_the_count() -> None:
    # out of the band until 4.7 s: the final stretch (0.3 s) is shorter than the 0.5 s hold
    v = _judge(_out_of_band(1.0, 4.7), [Event(1.0, "push", "")])
    assert v.outcome == "upright" and v.settling_time_s is None


def test_push_scenario_settling_counts_from_the_push() -> None:
    scenario = load_scenario("push")
    config = scenario.config
    push_s = config.pushes[0].time_s  # 1 s (scenarios/push.toml)
    run = loop.simulate(config, controllers.load("paper_dpp4"), name="paper_dpp4")
    assert run.outcome == "balanced"
    inside = np.abs(run.tilt_rad) <= math.radians(config.settle_band_deg)
    t_s = run.time_s[np.flatnonzero(~inside)[-1] + 1]  # entered the band for good
    assert t_s > push_s
    assert run.settling_time_s == pytest.approx(t_s - push_s, abs=1e-9)
