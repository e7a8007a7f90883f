"""A multi-measurement controller on the linear plant: the loop broken at the plant input.

Sources: the loop built by hand with python-control (``interconnect`` of the full-state plant and
the controller, cut at the plant input; ``stability_margins`` of that SISO loop; ``feedback`` for
the closed loop and ``numpy.linalg.eigvals``), and the sign of the measured tilt (``tilt`` =
theta = -``tilt_error``), never this code's own output.
"""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.analysis import initial_tilt_response, margins, verdict
from sbtwb_sim.cli import main
from sbtwb_sim.plant import linear_plant

INPUTS = ["tilt", "tilt_rate", "wheel_speed"]


def _full_state_plant() -> control.StateSpace:
    """The plant with its three states measured, outputs named as the controller's inputs."""
    P = linear_plant()
    return control.ss(P.A, P.B, np.eye(3), np.zeros((3, 1)), inputs=["U"], outputs=INPUTS)


def _lqg() -> control.StateSpace:
    return controllers.load("designed_lqg")


def _filtered_lqg() -> control.StateSpace:
    """designed_lqg's gain behind a first-order lag of 50 rad/s: a dynamic 1x3 controller."""
    K = np.asarray(_lqg().D, dtype=float)
    return control.ss([[-50.0]], 50.0 * K, [[1.0]], [[0.0, 0.0, 0.0]], inputs=INPUTS)


def _loop_by_hand(R: control.StateSpace) -> control.StateSpace:
    """``L`` at the plant input: inject U, read the controller's answer, negative-feedback sign."""
    Rn = control.ss(R.A, R.B, R.C, R.D, inputs=INPUTS, outputs=["voltage"])
    return -control.interconnect([_full_state_plant(), Rn], inputs=["U"], outputs=["voltage"])


def _closed_loop_poles_by_hand(R: control.StateSpace) -> np.ndarray:
    # u = R y: feedback(P, -R) closes u = r + R y
    cl = control.feedback(_full_state_plant(), -control.ss(R.A, R.B, R.C, R.D))
    return np.sort_complex(np.linalg.eigvals(np.asarray(cl.A, dtype=float)))


@pytest.mark.parametrize("make", [_lqg, _filtered_lqg], ids=["static", "filtered"])
def test_multi_measurement_margins_are_those_of_the_loop_broken_at_the_plant_input(make) -> None:
    R = make()
    gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(_loop_by_hand(R))
    m = margins(linear_plant(), R)
    assert m.defined and m.nyquist["consistent"]
    # one phase crossover, below unit gain (the plant's unstable pole): the lower gain margin
    assert gm < 1.0 and m.gain_lower == pytest.approx(gm, rel=1e-8) and m.gain_upper is None
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-8)
    assert m.phase_margin_omega == pytest.approx(wgc, rel=1e-8)
    assert m.delay_margin_s == pytest.approx(math.radians(pm) / wgc, rel=1e-8)


@pytest.mark.parametrize("make", [_lqg, _filtered_lqg], ids=["static", "filtered"])
def test_multi_measurement_verdict_rests_on_the_closed_loop_eigenvalues(make) -> None:
    R = make()
    expected = _closed_loop_poles_by_hand(R)
    v = verdict(linear_plant(), R)
    np.testing.assert_allclose(np.sort_complex(v.poles), expected, rtol=1e-9, atol=1e-12)
    assert np.all(expected.real < 0) and v.stable is True and v.label == "stable"


def test_multi_measurement_response_is_the_closed_loop_released_from_a_tilt() -> None:
    R = _filtered_lqg()
    theta0 = math.radians(1.0)
    r = initial_tilt_response(linear_plant(), R, theta0, duration_s=2.0, dt_s=1e-3)
    cl = control.feedback(_full_state_plant(), -control.ss(R.A, R.B, R.C, R.D))
    t = np.arange(2001) * 1e-3
    expected = control.initial_response(cl, T=t, X0=[theta0, 0.0, 0.0, 0.0]).outputs[0]
    np.testing.assert_allclose(r.tilt_rad, expected, rtol=1e-6, atol=1e-9 * theta0)
    # the feed-through acts at once: U(0) = K [theta0, 0, 0] for the static gain
    r0 = initial_tilt_response(linear_plant(), _lqg(), theta0, duration_s=0.01)
    assert r0.voltage_v[0] == pytest.approx(float(np.asarray(_lqg().D)[0, 0]) * theta0)


def test_a_measured_tilt_is_the_opposite_of_the_tilt_error() -> None:
    paper = controllers.load("paper_dpp4")
    tilt = control.ss(paper.A, -np.asarray(paper.B), paper.C, -np.asarray(paper.D), inputs=["tilt"])
    a = np.sort_complex(verdict(linear_plant(), paper).poles)
    b = np.sort_complex(verdict(linear_plant(), tilt).poles)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    assert margins(linear_plant(), tilt).phase_margin_deg == pytest.approx(
        margins(linear_plant(), paper).phase_margin_deg, rel=1e-9
    )


def test_analyze_command_takes_a_multi_measurement_controller(capsys) -> None:
    code = main(["analyze", "designed_lqg", "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    rec = json.loads(out.out)
    assert rec["verdict"]["label"] == "stable"
    assert rec["description"]["inputs"] == INPUTS and rec["description"]["order"] == 0
    _gm, pm, *_ = control.stability_margins(_loop_by_hand(_lqg()))
    assert rec["margins"]["phase_margin_deg"] == pytest.approx(pm, rel=1e-8)
    assert rec["response"]["settling_time_s"] is not None
    code = main(["analyze", "designed_lqg"])
    text = capsys.readouterr().out
    assert code == 0 and "verdict: STABLE" in text and "tilt, tilt_rate, wheel_speed" in text
