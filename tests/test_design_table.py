"""The table of every controller (sbtwb_sim.design.table).

Sources: LQR theory (Kalman's return-difference inequality |1 + L(jw)| >= 1 for a state-feedback
LQR loop broken at the plant input: gain margin at least [1/2, inf), phase margin at least 60 deg)
and the physical bounds of issue 9 (no capture above 5.795 deg at 15 V or 2.124 deg at 20 A).
"""

from __future__ import annotations

import math

from sbtwb_sim import controllers
from sbtwb_sim.analysis import margins
from sbtwb_sim.design.table import (
    row_names,
    table_markdown,
    table_row,
)
from sbtwb_sim.plant import linear_plant


def test_row_names_cover_every_group() -> None:
    rows = row_names()
    groups = {g for g, _ in rows}
    assert groups == {"paper (printed)", "paper (computed)", "designed", "designed, reduced"}
    names = [n for _, n in rows]
    assert "paper_r15" in names and "r15_dpp4" in names and "r15_balanced4" in names
    assert ("designed", "designed_lqg") in rows and (
        "designed, reduced",
        "designed_hinf_dpp",
    ) in rows
    assert len(names) == len(set(names))


def test_lqr_margins_meet_the_return_difference_guarantee() -> None:
    m = margins(linear_plant(), controllers.load("designed_lqg")).headline()
    assert m["gain_upper_db"] is None  # no upper bound
    assert m["gain_lower_db"] is None or m["gain_lower_db"] <= 20 * math.log10(0.5) + 1e-6
    assert m["phase_margin_deg"] is not None and abs(m["phase_margin_deg"]) >= 60.0 - 1e-6


def test_one_row_measured_and_bounded() -> None:
    row = table_row("designed", "designed_lqg", "conditioning", resolution_deg=0.4)
    assert row.order == 0 and row.inputs == "tilt, tilt_rate, wheel_speed"
    assert 4.8 <= row.capture_15v_deg <= 5.795 + 0.4  # bound: issue 9, nonlinear full voltage
    assert 1.4 <= row.capture_20a_deg <= 2.124 + 0.4  # bound: asin(Km 20 / (B g))
    assert row.outcome_1deg == "balanced" and row.settling_time_s is not None
    assert row.max_abs_voltage_v <= 15.0 + 1e-9
    text = table_markdown([row])
    assert "| designed | designed_lqg | 0 | conditioning |" in text


def test_impossible_reduction_is_a_row_with_a_note() -> None:
    # the real-block DPP variant of paper_r15 at order 4 would split a complex pair (its own check)
    row = table_row("paper (computed)", "r15_dpp-real4", "none")
    assert "not computed" in row.note and "complex pole pair" in row.note
    assert math.isnan(row.capture_15v_deg)
    assert "not computed" in table_markdown([row])
