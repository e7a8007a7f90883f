"""The capture search on both signs of the start.

Expected values: a fake loop with known, different boundaries on each side (the search must find
each to its resolution); and theory for the real loop: with the ideal sensor, a start from rest
and no disturbance, the bicycle, the motor, the supply limit and the controller are all odd in
theta (every term of eq. (5) and of MuJoCo's hinge model changes sign with the state), so the run
from -theta0 is the run from +theta0 with every signal negated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.capture import capture_angle, capture_config
from sbtwb_sim.loop import simulate_batch


@dataclass
class _Fake:
    outcome: str


def _window(low: float, high: float, calls: list[float]):
    def sim(config, controller, *, name, params=None):
        calls.append(config.theta0_deg)
        return _Fake("balanced" if low < config.theta0_deg < high else "fell")

    return sim


def test_each_sign_is_searched_to_the_resolution() -> None:
    calls: list[float] = []
    res = capture_angle(None, name="x", simulate=_window(-3.9, 5.77, calls))
    assert res.positive_deg is not None and res.negative_deg is not None
    assert 5.77 - 0.05 <= res.positive_deg < 5.77
    assert -3.9 < res.negative_deg <= -3.9 + 0.05
    assert res.capture_angle_deg == -res.negative_deg  # the smaller magnitude
    # the first failure is the negative side's, in magnitude
    assert res.capture_angle_deg < 3.9 <= res.first_failure_deg <= res.capture_angle_deg + 0.05
    assert res.monotonic and not res.top_captured
    assert any(t < 0 for t, _ in res.trials) and any(t > 0 for t, _ in res.trials)
    assert len(calls) == len(set(calls))


def test_the_positive_side_only() -> None:
    res = capture_angle(None, name="x", simulate=_window(-3.9, 5.77, []), signs="positive")
    assert res.negative_deg is None and res.capture_angle_deg == res.positive_deg
    assert all(t > 0 for t, _ in res.trials)
    with pytest.raises(ValueError):
        capture_angle(None, name="x", simulate=_window(-1, 1, []), signs="negative")


def test_one_side_captures_nothing() -> None:
    res = capture_angle(None, name="x", simulate=_window(-0.01, 2.0, []))
    assert res.negative_deg == 0.0 and res.capture_angle_deg == 0.0
    assert res.first_failure_deg == 0.05


def test_the_ideal_loop_is_odd_in_theta() -> None:
    configs = [capture_config(theta0, 15.0, 2.0) for theta0 in (4.0, -4.0)]
    plus, minus = simulate_batch(configs, controllers.load("designed_lqg"), name="lqg")
    np.testing.assert_allclose(minus.tilt_rad, -plus.tilt_rad, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(
        minus.voltage_applied_v, -plus.voltage_applied_v, rtol=0.0, atol=1e-9
    )
    assert minus.outcome == plus.outcome


@pytest.mark.slow
def test_capture_with_the_imu_reports_both_signs(capsys) -> None:
    """The review's case: ``capture --sensor imu designed_lqg`` searches both signs. Neither side
    can pass the nonlinear 15 V bound (5.795 deg, test_design.py's ODE solve)."""
    import json

    from sbtwb_sim.cli import main

    assert main(["capture", "designed_lqg", "--sensor", "imu", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    pos, neg = data["positive_deg"], data["negative_deg"]
    assert 0.0 < pos <= 5.795 + data["resolution_deg"]
    assert -5.795 - data["resolution_deg"] <= neg < 0.0
    assert data["capture_angle_deg"] == min(pos, -neg)
    assert data["monotonic"] is True
    assert any(t < 0 for t, _ in data["trials"]) and any(t > 0 for t, _ in data["trials"])
