"""Closed loop, verdict and the initial-tilt response (sbtwb_sim.analysis)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.linalg

from sbtwb_sim import controllers
from sbtwb_sim.analysis import closed_loop, initial_tilt_response, tilt_metrics, verdict
from sbtwb_sim.errors import InputError
from sbtwb_sim.plant import linear_plant


@pytest.fixture(scope="module")
def plant() -> control.StateSpace:
    return linear_plant()


def test_closed_loop_matches_python_control_feedback(plant) -> None:
    """Same loop as control.feedback for w -> theta, and U = R (w - theta)."""
    R = controllers.load("paper_dpp5")
    cl = closed_loop(plant, R)
    assert cl.input_labels == ["w"] and cl.output_labels == ["theta", "U"]
    assert cl.nstates == plant.nstates + R.nstates
    ref = control.feedback(control.series(R, plant), 1)
    for w in (0.3, 2.0, 17.0):
        g = cl(1j * w)
        assert g[0, 0] == pytest.approx(complex(ref(1j * w)), rel=1e-9)
        # U = R (w - theta) = R (1 - T)
        assert g[1, 0] == pytest.approx(complex(R(1j * w)) * (1 - g[0, 0]), rel=1e-9)


def test_closed_loop_with_plant_feedthrough() -> None:
    """A plant with D != 0 (algebraic loop) still gives T = RP / (1 + RP)."""
    P = control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.5]])
    R = control.ss([[-3.0]], [[1.0]], [[1.0]], [[2.0]])
    cl = closed_loop(P, R)
    s = 0.7j
    L = complex(R(s)) * complex(P(s))
    assert cl(s)[0, 0] == pytest.approx(L / (1 + L), rel=1e-12)
    with pytest.raises(InputError):
        closed_loop(P, control.ss([[-3.0]], [[1.0]], [[1.0]], [[-2.0]]))


def test_eq7_hidden_flywheel_mode_and_stable(plant) -> None:
    v = verdict(plant, controllers.load("paper_r15"))
    assert v.stable is True and v.label == "stable"
    assert len(v.hidden_modes) == 1
    mode = v.hidden_modes[0]
    assert abs(mode.pole) < 1e-10
    assert "flywheel-speed drift" in mode.reason
    assert mode.theta_per_theta0 < 1e-12
    # every judged pole well inside the left half-plane; the root at ~1e-14 is not among them
    assert np.all(v.judged_poles.real < -0.1)
    assert v.judged_poles.size == v.poles.size - 1


@pytest.mark.parametrize("name", ["paper_dpp4", "paper_dpp5"])
def test_table2_near_origin_pair_handled(plant, name) -> None:
    """The printed +-1e-8 j pair: reported as controller poles in the band, one hidden mode."""
    v = verdict(plant, controllers.load(name))
    assert v.label == "stable"
    assert v.controller_axis_poles.size == 2
    assert np.all(np.abs(v.controller_axis_poles.imag) > 1e-9)
    assert len(v.hidden_modes) == 1


def test_third_order_is_unstable(plant) -> None:
    v = verdict(plant, controllers.load("paper_dpp3"))
    assert v.stable is False and v.label == "unstable"
    assert np.all(v.unstable_poles.real > 0.1)


def test_verdict_does_not_rest_on_round_off(plant) -> None:
    """Shift the hidden root across the axis by 1e-13: the verdict does not change."""
    R = controllers.load("paper_r15")
    base = verdict(plant, R)
    for eps in (1e-13, -1e-13):
        Rs = control.ss(R.A + eps * np.eye(R.nstates), R.B, R.C, R.D)
        assert verdict(plant, Rs).label == base.label


def test_visible_axis_mode_is_marginal() -> None:
    """An undamped oscillator in the loop that shows in theta: marginal, stable is None."""
    P = control.ss([[0.0, 1.0], [-4.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    R = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]])
    v = verdict(P, R)
    assert v.stable is None and v.label == "marginal"


def test_unstable_hidden_mode_is_judged() -> None:
    """A hidden mode off the axis (Re = +1) still makes the loop unstable."""
    P = control.ss([[-1.0, 0.0], [0.0, 1.0]], [[1.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    R = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    assert verdict(P, R).label == "unstable"


def test_response_is_the_exact_lti_solution(plant) -> None:
    R = controllers.load("paper_dpp4")
    r = initial_tilt_response(plant, R, theta0_rad=math.pi / 180, duration_s=2.0, dt_s=1e-3)
    assert r.time_s[-1] == pytest.approx(2.0)
    assert r.tilt_rad[0] == pytest.approx(math.pi / 180)
    assert r.voltage_v[0] == pytest.approx(-float(R.D[0, 0]) * math.pi / 180)
    cl = closed_loop(plant, R)
    x0 = np.zeros(cl.nstates)
    x0[0] = math.pi / 180
    for t in (0.137, 1.5):
        k = round(t / 1e-3)
        x = scipy.linalg.expm(np.asarray(cl.A) * r.time_s[k]) @ x0
        assert r.tilt_rad[k] == pytest.approx(x[0], rel=1e-7, abs=1e-12)
    # the response is linear in theta0
    r2 = initial_tilt_response(plant, R, theta0_rad=2 * math.pi / 180, duration_s=2.0)
    np.testing.assert_allclose(r2.tilt_rad, 2 * r.tilt_rad, rtol=1e-9, atol=1e-15)


def test_metrics_on_a_known_signal() -> None:
    """A damped cosine: crossings, overshoot and settling from their definitions."""
    t = np.linspace(0.0, 10.0, 100001)
    sigma, w = 1.0, 2 * math.pi
    y = np.exp(-sigma * t) * np.cos(w * t)
    m = tilt_metrics(t, y, 1.0)
    # deepest undershoot where tan(w t) = -sigma / w, in the first negative half-period
    phase = math.pi - math.atan(sigma / w)
    expected_os = math.exp(-sigma * phase / w) * math.cos(math.atan(sigma / w))
    assert m["overshoot"] == pytest.approx(expected_os, rel=1e-6)
    # settles when the envelope falls below 2 %: t = ln 50 = 3.91 s (within a half-period)
    assert 3.4 < m["settling_time_s"] <= math.log(50) + 1e-3
    # zero crossings at 0.25, 0.75, ...; counted as oscillations while the next swing leaves 2 %
    expected = sum(
        1
        for k in range(40)
        if (tc := 0.25 + 0.5 * k) < 10 and np.max(np.abs(y[(t > tc) & (t < tc + 0.5)])) > 0.02
    )
    assert m["oscillations"] == expected
    assert m["zero_crossings"] == 20


def test_response_metrics_of_unstable_loop(plant) -> None:
    r = initial_tilt_response(plant, controllers.load("paper_dpp3"), duration_s=2.0)
    assert r.settling_time_s is None
    assert r.peak_abs_tilt_rad > 1.0


def test_bad_inputs(plant) -> None:
    R = controllers.load("paper_dpp4")
    with pytest.raises(InputError):
        initial_tilt_response(plant, R, dt_s=0.0)
    with pytest.raises(InputError):
        initial_tilt_response(plant, R, theta0_rad=0.0)
    with pytest.raises(InputError):
        verdict(plant, control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], dt=0.01))
    with pytest.raises(InputError):
        closed_loop(plant, control.ss([[-1.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]]))
