"""Margins and the Nyquist count (sbtwb_sim.analysis.margins)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.analysis import closed_loop, loop_response, margins, siso_response
from sbtwb_sim.analysis.margins import _count_unstable, _scaled
from sbtwb_sim.plant import linear_plant


@pytest.fixture(scope="module")
def plant() -> control.StateSpace:
    return linear_plant()


def test_siso_response_matches_python_control() -> None:
    sys = control.ss(control.tf([1.0, 3.0, 2.0], [1.0, 0.4, 9.0, 1.0]))
    w = np.array([0.01, 0.5, 3.0, 40.0])
    expected = np.array([complex(sys(1j * x)) for x in w])
    np.testing.assert_allclose(siso_response(sys, w), expected, rtol=1e-12)


def test_agrees_with_stability_margins_on_a_simple_stable_loop() -> None:
    P = control.ss(control.tf([1.0], [1.0, 2.0, 1.0]))
    R = control.ss(control.tf([20.0], [1.0, 3.0]))
    m = margins(P, R)
    gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(control.series(R, P))
    assert m.defined
    assert m.gain_upper == pytest.approx(gm, rel=1e-8)
    assert m.gain_lower is None
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-8)
    assert m.phase_margin_omega == pytest.approx(wgc, rel=1e-8)
    assert m.delay_margin_s == pytest.approx(math.radians(pm) / wgc, rel=1e-8)
    assert m.nyquist["consistent"]


# SISO (tilt-error) controllers: margins() takes the loop R P; a multi-measurement controller's
# loop is cut at the plant input by sbtwb_sim.design.table.loop_margins (tests/test_design_table).
_SISO = [n for n in controllers.available() if controllers.load_spec(n).inputs == ("tilt_error",)]


@pytest.mark.parametrize("name", _SISO)
def test_nyquist_count_agrees_with_eigenvalues(plant, name) -> None:
    m = margins(plant, controllers.load(name))
    assert m.nyquist["consistent"], m.nyquist


def test_eq7_gain_interval_is_real(plant) -> None:
    """The stable gain range of eq. (7): stable inside, unstable just outside, both sides."""
    R = controllers.load("paper_r15")
    m = margins(plant, R)
    assert m.defined and m.gain_interval_checked
    assert m.gain_lower is not None and m.gain_lower < 1.0
    assert m.gain_upper is not None and m.gain_upper > 1.0
    for k in (m.gain_lower * 1.05, 1.0, m.gain_upper * 0.95):
        assert _count_unstable(plant, _scaled(R, k), 1e-6) == 0
    for k in (m.gain_lower * 0.9, m.gain_upper * 1.1):
        assert _count_unstable(plant, _scaled(R, k), 1e-6) > 0


def test_delay_margin_is_where_a_delay_destabilises(plant) -> None:
    """A Pade delay just below the delay margin keeps the loop stable, just above it does not."""
    R = controllers.load("paper_dpp4")
    m = margins(plant, R)
    assert m.delay_margin_s is not None and m.delay_margin_s > 0
    for factor, stable in ((0.9, True), (1.1, False)):
        num, den = control.pade(factor * m.delay_margin_s, 9)
        delayed = control.series(control.ss(control.tf(num, den)), R)
        ev = np.linalg.eigvals(np.asarray(closed_loop(plant, delayed).A))
        assert bool(np.all(ev.real < 1e-6 * np.max(np.abs(ev)))) is stable


def test_loop_response_is_r_times_p(plant) -> None:
    R = controllers.load("paper_dpp5")
    w = np.array([0.1, 1.0, 10.0])
    expected = [complex(R(1j * x)) * complex(plant(1j * x)) for x in w]
    np.testing.assert_allclose(loop_response(plant, R, w), expected, rtol=1e-10)


def test_unstable_loop_has_no_margins(plant) -> None:
    m = margins(plant, controllers.load("paper_dpp3"))
    assert not m.defined
    assert m.gain_upper is None and m.phase_margin_deg is None and m.delay_margin_s is None


def _random_loop(data) -> tuple[control.StateSpace, control.StateSpace]:
    from hypothesis import strategies as st

    def system(n: int) -> control.StateSpace:
        A = np.array(data.draw(st.lists(st.floats(-5, 5), min_size=n * n, max_size=n * n)))
        B = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n)))
        C = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n)))
        d = data.draw(st.floats(-2, 2))
        return control.ss(A.reshape(n, n), B.reshape(n, 1), C.reshape(1, n), [[d]])

    P = system(data.draw(st.integers(1, 3)))
    P = control.ss(P.A, P.B, P.C, [[0.0]])
    R = system(data.draw(st.integers(1, 3)))
    return P, R


def test_nyquist_count_on_random_loops() -> None:
    """Random SISO loops, stable or not: the grid's Nyquist count equals the eigenvalue count."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    @settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.data())
    def check(data) -> None:
        from hypothesis import assume

        P, R = _random_loop(data)
        roots = np.concatenate(
            [
                np.linalg.eigvals(np.asarray(closed_loop(P, R).A)),
                np.linalg.eigvals(np.asarray(P.A)),
                np.linalg.eigvals(np.asarray(R.A)),
            ]
        )
        assume(np.min(np.abs(roots.real)) > 1e-2)  # no root on or near the imaginary axis
        m = margins(P, R)
        assert m.nyquist["consistent"], m.nyquist

    check()
