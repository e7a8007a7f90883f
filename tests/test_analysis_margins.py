"""Margins and the Nyquist count (sbtwb_sim.analysis.margins)."""

from __future__ import annotations

import functools
import math
import time

import control
import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from sbtwb_sim import controllers
from sbtwb_sim.analysis import closed_loop, loop_response, margins, siso_response
from sbtwb_sim.analysis.margins import _brackets, _count_unstable, _scaled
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


# SISO (tilt-error) controllers: margins() takes the loop R P; multi-measurement controllers' loops
# are cut at the plant input too (tests/test_analysis_multi.py).
_SISO = [n for n in controllers.available() if controllers.load_spec(n).inputs == ("tilt_error",)]


def _eigenvalue_counts(
    P: control.StateSpace, R: control.StateSpace, tol_rel: float = 1e-6
) -> tuple[int, int, int, int]:
    """Open-loop RHP poles, open-loop origin roots, closed-loop RHP and origin roots.

    Independent of the code under test: numpy eigenvalues of the plant, of the controller and
    of python-control's closed loop ``feedback(P R, 1)``. A root within ``tol_rel`` times the
    largest closed-loop magnitude of the origin is an origin root (the Nyquist indentation).
    """
    ev_cl = np.linalg.eigvals(np.asarray(control.feedback(control.series(R, P), 1).A))
    ev_ol = np.concatenate([np.linalg.eigvals(np.asarray(s.A)) for s in (P, R)])
    tol = tol_rel * max(1.0, float(np.max(np.abs(ev_cl))))

    def rhp(ev: np.ndarray) -> int:
        return int(np.count_nonzero((ev.real > tol) & (np.abs(ev) > tol)))

    def origin(ev: np.ndarray) -> int:
        return int(np.count_nonzero(np.abs(ev) <= tol))

    return rhp(ev_ol), origin(ev_ol), rhp(ev_cl), origin(ev_cl)


def _assert_nyquist_theorem(m, P: control.StateSpace, R: control.StateSpace) -> None:
    """The grid's winding satisfies ``Z = P - W + (n0_ol - n0_cl) / 2`` with the eigenvalues'
    own counts, and the reported counts are the eigenvalues'."""
    p_rhp, n0_ol, z_rhp, n0_cl = _eigenvalue_counts(P, R)
    predicted = p_rhp - m.nyquist["winding_ccw"] + (n0_ol - n0_cl) / 2.0
    assert abs(predicted - round(predicted)) < 0.25, (predicted, m.nyquist)
    assert round(predicted) == z_rhp, (predicted, z_rhp, m.nyquist)
    assert m.nyquist["eigenvalue_unstable"] == z_rhp, m.nyquist
    assert m.nyquist["open_loop_rhp_poles"] == p_rhp, m.nyquist


@pytest.mark.parametrize("name", _SISO)
def test_nyquist_count_agrees_with_eigenvalues(plant, name) -> None:
    R = controllers.load(name)
    m = margins(plant, R)
    assert m.nyquist["consistent"], m.nyquist
    _assert_nyquist_theorem(m, plant, R)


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


def _ss(A, B, C, d=0.0) -> control.StateSpace:
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    return control.ss(
        A, np.reshape(np.asarray(B, float), (n, 1)), np.reshape(np.asarray(C, float), (1, n)), [[d]]
    )


def _hidden_rhp_plant(pole: float = 6.9, angle: float = 0.7) -> control.StateSpace:
    """A plant whose transfer is 0 but computes as round-off: an unstable pole hidden from u.

    ``A0 = [[pole, 1.3], [0, -2]]``, ``B0 = e1``, ``C0 = e2``: ``C0 (sI - A0)^-1 B0 = 0``
    exactly; rotated by ``angle``, ``P(j w)`` is round-off noise of both signs at every w.
    """
    c, s = math.cos(angle), math.sin(angle)
    T = np.array([[c, -s], [s, c]])
    A0 = np.array([[pole, 1.3], [0.0, -2.0]])
    return _ss(T @ A0 @ T.T, T @ [1.0, 0.0], np.array([0.0, 1.0]) @ T.T)


# The loop that hung the suite for over 25 minutes (issue 13): one right-half-plane open-loop
# pole, band 6.9e-6 (max |closed-loop root| 6.9), grid up to 6.9e4 rad/s, and L(j w) zero to
# round-off, so Im L changed sign between almost every pair of samples and each change started
# a root search. Reconstructed: the draw itself was lost (the old test kept no database).
HUNG_LOOP = (_hidden_rhp_plant(), _ss([[-1.0]], [1.0], [2.0], 0.5))

# A draw of the original strategy that refined the grid to 650 000 points (2.2 s, loaded) before
# the subnormal floor: the controller's C = 2.2e-313 makes |L| subnormal, whose phase and
# magnitude are noise.
SUBNORMAL_LOOP = (
    _ss(
        [
            [-4.490732366322261, 2.2250738585e-313, -1.9],
            [7.41066610734421e-309, -2.42113748444523, -0.75080445183319],
            [-1.7132725106979003, 2.2250738585e-313, 0.0],
        ],
        [-2.5706285185392748, 0.0, 0.0],
        [0.0, 0.0, -1.9],
    ),
    _ss([[0.0]], [-1.7132725106979003], [2.2250738585e-313], 0.0),
)


def _near_cancellation(z: float, delta: float, k: float) -> control.StateSpace:
    """``k (s + z) / (s + z (1 + delta))`` realised as ``k + k (z - p) / (s + p)``: real to
    round-off over the whole axis when ``delta`` is ~eps."""
    p = z * (1.0 + delta)
    return _ss([[-p]], [1.0], [k * (z - p)], k)


@st.composite
def small_loops(draw: st.DrawFn) -> tuple[control.StateSpace, control.StateSpace]:
    """Plant (order 1-3, D = 0) and controller (order 1-3), entries as the original test drew."""

    def system(n: int) -> control.StateSpace:
        A = draw(st.lists(st.floats(-5, 5), min_size=n * n, max_size=n * n))
        B = draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n))
        C = draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n))
        d = draw(st.floats(-2, 2))
        return _ss(np.reshape(A, (n, n)), B, C, d)

    P = system(draw(st.integers(1, 3)))
    P = control.ss(P.A, P.B, P.C, [[0.0]])
    return P, system(draw(st.integers(1, 3)))


@st.composite
def loops_up_to_order_30(draw: st.DrawFn) -> tuple[control.StateSpace, control.StateSpace]:
    """Loops of total order 2-30: dense random, or with L(j w) real or zero to round-off."""
    kind = draw(st.sampled_from(["dense", "hidden", "cancelling"]))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n_p = draw(st.integers(1, 15))
    n_r = draw(st.integers(1, 30 - n_p))
    scale = 10.0 ** draw(st.integers(-2, 2))

    def dense(n: int) -> control.StateSpace:
        A = scale * rng.standard_normal((n, n)) - scale * draw(st.floats(0, 2)) * np.eye(n)
        return _ss(A, rng.standard_normal(n), rng.standard_normal(n), rng.standard_normal())

    R = dense(n_r)
    if kind == "dense":
        P = dense(n_p)
        P = control.ss(P.A, P.B, P.C, [[0.0]])
    elif kind == "hidden":  # P = 0 to round-off: L is noise of both signs everywhere
        H = _hidden_rhp_plant(pole=scale * draw(st.floats(0.1, 10)), angle=draw(st.floats(0, 3)))
        P = control.append(H, dense(max(n_p - 2, 1))) if n_p > 2 else H
        if P.ninputs > 1:  # the hidden block alone drives the output: transfer 0
            P = control.ss(P.A, P.B[:, :1], P.C[:1, :], [[0.0]])
    else:  # L = R * (1 - tiny): the Nyquist curve of R, doubled by round-off noise
        delta = 10.0 ** draw(st.floats(-16, -10))
        P = _near_cancellation(scale, delta, draw(st.floats(0.1, 10)))
    return P, R


@example(loop=HUNG_LOOP)
@settings(max_examples=15)
@given(loop=small_loops())
def test_nyquist_count_on_random_loops(loop) -> None:
    """Random SISO loops, stable or not: the grid's Nyquist count equals the eigenvalue count."""
    P, R = loop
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
    _assert_nyquist_theorem(m, P, R)


HANG_FACTOR = 25.0
"""The bound on one margins() call, in units of a baseline timed in the same test: evaluating
one order-30 system at 10 000 frequencies. margins() evaluates each factor at most at
``_MAX_POINTS`` = 100 000 frequencies (10 baselines each, both factors together at most order 30)
plus eigenvalue problems of order <= 30; random loops take 0.5-2 baselines (under load as idle).
A guard against unbounded searches that the machine's load cannot trip, not a performance claim
(speed is measured in bench/). Measured: at most 1.3 s per call with the load average at 15 on the
2-core machine, ~0.3 s at load 5; the issue's budget is 1 s on the idle machine."""


@functools.cache
def _baseline_s() -> float:
    """Timed once per session (the fastest of three)."""
    from sbtwb_sim.analysis.frequency import FrequencyResponse

    rng = np.random.default_rng(0)
    A = rng.standard_normal((30, 30)) - 6.0 * np.eye(30)
    ref = FrequencyResponse(_ss(A, rng.standard_normal(30), rng.standard_normal(30)))
    w = np.geomspace(1e-3, 1e4, 10_000)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        ref(w)
        times.append(time.perf_counter() - t0)
    return min(times)


@example(loop=HUNG_LOOP)
@example(loop=SUBNORMAL_LOOP)
@settings(max_examples=12, deadline=None)  # its own load-independent bound replaces the deadline
@given(loop=loops_up_to_order_30())
def test_margins_cost_is_bounded_on_loops_up_to_order_30(loop) -> None:
    """No loop up to order 30 makes margins() search or refine without bound."""
    P, R = loop
    baseline = _baseline_s()
    t0 = time.perf_counter()
    m = margins(P, R)
    elapsed = time.perf_counter() - t0
    n = P.nstates + R.nstates
    assert elapsed <= HANG_FACTOR * baseline, (elapsed, baseline, n, m.grid)
    assert m.grid["points"] <= 100_000
    assert len(m.phase_crossovers) <= 2 * n + 2 and len(m.gain_crossovers) <= 2 * n + 2


def test_round_off_sign_changes_start_no_root_search(monkeypatch) -> None:
    """On the loop that hung, Im L and |L| - 1 are round-off: no bracket, no brentq call."""
    import scipy.optimize

    calls = []
    real = scipy.optimize.brentq

    def counting(*args, **kwargs):
        calls.append(args[1:3])
        return real(*args, **kwargs)

    monkeypatch.setattr(scipy.optimize, "brentq", counting)
    m = margins(*HUNG_LOOP)
    assert calls == []
    assert m.phase_crossovers == [] and m.gain_crossovers == []
    assert m.nyquist["consistent"] and m.nyquist["open_loop_rhp_poles"] == 1
    assert m.grid["points"] < 10_000  # not refined where |L| is round-off


def test_brackets_merge_a_round_off_stretch_into_one_crossing() -> None:
    """+ , noise of both signs , - : one crossing; + , noise , + : none; cap respected."""
    floor = np.full(9, 1e-12)
    noise = np.array([3e-13, -4e-13, 2e-13, -1e-13, 5e-13])
    f = np.concatenate([[1.0, 0.5], noise, [-0.5, -1.0]])
    assert _brackets(f, floor, cap=10) == ([(1, 7)], 0)
    f_touch = np.concatenate([[1.0, 0.5], noise, [0.5, 1.0]])
    assert _brackets(f_touch, floor, cap=10) == ([], 0)
    alternating = np.array([1.0, -1.0, 1.0, -1.0, 1e-3, -1.0])
    pairs, dropped = _brackets(alternating, np.full(6, 1e-12), cap=2)
    assert dropped == 3 and len(pairs) == 2
    assert (3, 4) not in pairs and (4, 5) not in pairs  # the weakest brackets are dropped
