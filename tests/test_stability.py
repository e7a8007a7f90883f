"""Stability of every shipped scenario with each of its controllers, against measured outcomes.

The table below is the one place that says what each run does. Every entry was measured with
``sbtwb run SCENARIO`` (mujoco 4.0.1, the model of ``models/sbtwb.xml``, 1 kHz Tustin loop, 0.5 ms
physics, the scenario file's seed) on 2026-12-13; the comment gives the figures of that run
(max |theta|, settling time or fall, max |U|, share of samples saturated). These are
measurements, not wishes: if the physics changes, re-measure and update the table with a reason.
"""

from __future__ import annotations

import pytest

from sbtwb_sim import controllers
from sbtwb_sim.sim.loop import simulate
from sbtwb_sim.sim.scenario import available, load_scenario

# (scenario, controller, sweep value or None) -> outcome
EXPECTED: dict[tuple[str, str, float | None], str] = {
    # paper_initial_tilt: 1 deg, unlimited U, ideal sensor (Figs. 5, 6, 8, 9)
    ("paper_initial_tilt", "paper_r15", None): "balanced",  # 1.000 deg, settles 1.44 s, 178 V
    ("paper_initial_tilt", "paper_dpp5", None): "balanced",  # 1.000 deg, settles 1.44 s, 178 V
    ("paper_initial_tilt", "paper_dpp4", None): "balanced",  # 1.000 deg, settles 1.85 s, 178 V
    ("paper_initial_tilt", "paper_dpp3", None): "fell",  # unstable loop (Fig. 6), 946 V at the fall
    ("paper_initial_tilt", "paper_bt4", None): "fell",  # the paper's R_rb: falls (Fig. 8), 1298 V
    ("paper_initial_tilt", "paper_schur4", None): "fell",  # the paper's R_rc: falls (Fig. 8)
    # initial_tilt_15v: the same from 1 deg with U clipped to 15 V: every controller loses the
    # bike (its linear loop asks 185 V at t = 0; saturated 88-98 % of the samples until the
    # fall). Their 15 V capture angle is 0.955 deg (`sbtwb capture`), just below the 1 deg start.
    ("initial_tilt_15v", "paper_r15", None): "fell",  # fell, 88.7 % saturated
    ("initial_tilt_15v", "paper_dpp5", None): "fell",  # fell, 88.6 % saturated
    ("initial_tilt_15v", "paper_dpp4", None): "fell",  # fell, 88.1 % saturated
    ("initial_tilt_15v", "paper_dpp3", None): "fell",  # fell, 98.2 % saturated
    # push: 5 N for 0.1 s at 0.4 m, 15 V
    ("push", "paper_r15", None): "balanced",  # 2.26 deg, settles 3.55 s, 5.6 % saturated
    ("push", "paper_dpp5", None): "balanced",  # 2.26 deg, settles 3.49 s, 5.6 % saturated
    ("push", "paper_dpp4", None): "balanced",  # 2.30 deg, settles 3.95 s, 6.0 % saturated
    # side_wind: 2 N at 0.3 m from 1 s to 4 s, 15 V, 10 s
    ("side_wind", "paper_r15", None): "balanced",  # 0.77 deg, 6.6 V, flywheel ends at 55 rad/s
    ("side_wind", "paper_dpp5", None): "balanced",  # 0.77 deg, 6.6 V
    ("side_wind", "paper_dpp4", None): "balanced",  # 0.78 deg, 6.6 V
    # load_change: 2 kg at 0.4 m, 0.02 m off-centre, on 1 s, off 4 s, 15 V, 10 s
    ("load_change", "paper_r15", None): "balanced",  # 0.66 deg, 6.2 V
    ("load_change", "paper_dpp5", None): "balanced",  # 0.66 deg, 6.3 V
    ("load_change", "paper_dpp4", None): "balanced",  # 1.23 deg, reaches 15 V (1.2 % saturated)
    # sensor_noise: 0.5 deg, IMU at 0.05 m (noise, bias, complementary filter), seed 1, 15 V
    ("sensor_noise", "paper_r15", None): "balanced",  # 0.65 deg, ends within 0.04 deg
    ("sensor_noise", "paper_dpp5", None): "balanced",  # 0.65 deg
    ("sensor_noise", "paper_dpp4", None): "balanced",  # 0.67 deg
    # push_sweep: push of F N for 0.1 s at 0.4 m, 15 V: both controllers hold up to 4 N and
    # fall from 6 N (the push's 0.6 N s leaves the motor saturated 36 % of the time)
    ("push_sweep", "paper_r15", 0.0): "balanced",  # nothing happens
    ("push_sweep", "paper_dpp4", 0.0): "balanced",
    ("push_sweep", "paper_r15", 2.0): "balanced",  # 0.48 deg, 8.7 V, never saturated
    ("push_sweep", "paper_dpp4", 2.0): "balanced",  # 0.50 deg, 8.7 V
    ("push_sweep", "paper_r15", 4.0): "balanced",  # 1.06 deg, 1.1 % saturated
    ("push_sweep", "paper_dpp4", 4.0): "balanced",  # 1.09 deg, 1.1 % saturated
    ("push_sweep", "paper_r15", 6.0): "fell",  # 36.3 % saturated
    ("push_sweep", "paper_dpp4", 6.0): "fell",  # 36.1 % saturated
    ("push_sweep", "paper_r15", 8.0): "fell",
    ("push_sweep", "paper_dpp4", 8.0): "fell",
    ("push_sweep", "paper_r15", 10.0): "fell",
    ("push_sweep", "paper_dpp4", 10.0): "fell",
    ("push_sweep", "paper_r15", 20.0): "fell",
    ("push_sweep", "paper_dpp4", 20.0): "fell",
    ("push_sweep", "paper_r15", 40.0): "fell",
    ("push_sweep", "paper_dpp4", 40.0): "fell",
}


def _shipped_runs() -> set[tuple[str, str, float | None]]:
    runs = set()
    for name in available():
        scenario = load_scenario(name)
        for variant in scenario.variants:
            for ctrl in scenario.controllers:
                runs.add((name, ctrl, variant.sweep_value))
    return runs


def test_table_covers_every_shipped_run() -> None:
    assert set(EXPECTED) == _shipped_runs()


@pytest.mark.parametrize(("scenario", "controller", "value"), sorted(EXPECTED, key=str))
def test_outcome(scenario: str, controller: str, value: float | None) -> None:
    sc = load_scenario(scenario)
    (variant,) = [v for v in sc.variants if v.sweep_value == value]
    result = simulate(variant.config, controllers.load(controller), name=controller)
    expected = EXPECTED[(scenario, controller, value)]
    assert result.outcome == expected, (
        f"{scenario}/{controller}/{value}: {result.outcome} "
        f"(max {result.max_abs_tilt_deg:.3f} deg, {result.saturated_fraction:.1%} saturated)"
    )
    if expected == "fell":
        assert result.fall_time_s is not None and result.max_abs_tilt_deg > sc.config.fall_limit_deg
    if expected == "balanced":
        assert result.max_abs_tilt_deg < sc.config.fall_limit_deg
