"""Hypothesis properties of every reduction method on random stable and unstable systems.

The random systems are built from block-diagonal real forms with controlled pole locations (well
separated, away from the imaginary axis except for an optional exact pole at the origin) and a
random orthogonal similarity, with random B and C: well-conditioned and (generically) minimal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from sbtwb_sim.errors import ReductionError
from sbtwb_sim.reduction import METHODS, decompose, reduce, reduce_detailed
from sbtwb_sim.reduction.gramians import controllability_factor, observability_factor

SETTINGS = settings(max_examples=30)  # derandomised, with a deadline: the ci profile (conftest)


@dataclass
class Case:
    sys: control.StateSpace
    stable_poles: np.ndarray
    unstable_poles: np.ndarray


def _poles(rng: np.random.Generator, count: int, lo: float, hi: float) -> list[complex]:
    """``count`` states' worth of poles with real parts in [lo, hi] (sign kept), well separated."""
    out: list[complex] = []
    attempts = 0
    while sum(1 if p.imag == 0 else 2 for p in out) < count:
        attempts += 1
        left = count - sum(1 if p.imag == 0 else 2 for p in out)
        re_ = rng.uniform(lo, hi)
        pole = (
            complex(re_, rng.uniform(0.3, 6.0))
            if left >= 2 and rng.random() < 0.5
            else complex(re_)
        )
        if (
            all(abs(pole - q) > 0.25 and abs(pole - q.conjugate()) > 0.25 for q in out)
            or attempts > 200
        ):
            out.append(pole)
    return out


def _build(seed: int, n_stable: int, n_unstable: int, m: int, p: int, origin: bool) -> Case:
    rng = np.random.default_rng(seed)
    stable = _poles(rng, n_stable, -12.0, -0.3)
    unstable = ([0j] if origin and n_unstable > 0 else []) + _poles(
        rng, n_unstable - (1 if origin and n_unstable > 0 else 0), 0.3, 6.0
    )
    blocks = []
    for pole in stable + unstable:
        if pole.imag == 0:
            blocks.append(np.array([[pole.real]]))
        else:
            blocks.append(np.array([[pole.real, pole.imag], [-pole.imag, pole.real]]))
    A = scipy.linalg.block_diag(*blocks) if blocks else np.zeros((0, 0))
    n = A.shape[0]
    Q, _ = np.linalg.qr(rng.standard_normal((n, n))) if n else (np.zeros((0, 0)), None)
    A = Q @ A @ Q.T
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = rng.standard_normal((p, m))

    def expand(poles: list[complex]) -> np.ndarray:
        return np.array([z for q in poles for z in ((q,) if q.imag == 0 else (q, q.conjugate()))])

    return Case(control.ss(A, B, C, D), expand(stable), expand(unstable))


@st.composite
def cases(draw: st.DrawFn, unstable: bool = True, siso: bool = False, max_states: int = 11) -> Case:
    n_unstable = draw(st.integers(0, min(3, max_states - 1))) if unstable else 0
    n_stable = draw(st.integers(1, min(8, max_states - n_unstable)))
    m = 1 if siso else draw(st.integers(1, 3))
    p = 1 if siso else draw(st.integers(1, 3))
    origin = draw(st.booleans())
    seed = draw(st.integers(0, 2**31 - 1))
    return _build(seed, n_stable, n_unstable, m, p, origin)


def _close_to_any(poles: np.ndarray, targets: np.ndarray, rtol: float) -> bool:
    return all(np.min(np.abs(targets - z)) <= rtol * max(1.0, abs(z)) for z in poles)


def _freqresp(sys: control.StateSpace, w: np.ndarray) -> np.ndarray:
    return np.stack([np.atleast_2d(sys(1j * x)) for x in w])


W = np.logspace(-2, 2, 25)
POLE_METHODS = ("dpp", "dpp-front", "dpp-real", "modal")


def _reduce_or_nearest(case: Case, order: int, method: str) -> tuple[object, int]:
    """Reduce; if a pole-preserving method refuses to split a pair, use the order it proposes."""
    try:
        return reduce_detailed(case.sys, order, method), order
    except ReductionError as exc:
        if method not in POLE_METHODS or "split a complex pole pair" not in str(exc):
            raise
        proposed = [
            int(x) for x in re.findall(r"(\d+)", str(exc).split("nearest valid orders:")[1])
        ]
        assert proposed and all(abs(x - order) == 1 for x in proposed), str(exc)
        return reduce_detailed(case.sys, proposed[0], method), proposed[0]


@pytest.mark.parametrize("method", METHODS)
@SETTINGS
@given(case=cases(), data=st.data())
def test_reduced_system_properties(method: str, case: Case, data: st.DataObject) -> None:
    n = case.sys.nstates
    n_u = case.unstable_poles.size
    assert decompose(case.sys).n_unstable == n_u
    order = data.draw(st.integers(n_u, n), label="order")
    res, order = _reduce_or_nearest(case, order, method)
    red = res.system
    # the requested order, a real result
    assert red.nstates == order and res.order == order
    for k in "ABCD":
        mat = np.asarray(getattr(red, k))
        assert np.isrealobj(mat) and np.all(np.isfinite(mat))
    assert red.ninputs == case.sys.ninputs and red.noutputs == case.sys.noutputs
    poles = np.linalg.eigvals(red.A) if order else np.zeros(0)
    # every unstable pole kept (exactly, to rounding)
    assert res.n_unstable == n_u
    assert _close_to_any(case.unstable_poles, poles, 1e-7)
    assert np.all(np.sort(poles.real)[: order - n_u] < 0) if order > n_u else True
    # D kept (spa matches the DC gain instead, so it changes D by design)
    if method != "spa":
        assert np.allclose(red.D, case.sys.D, rtol=0, atol=1e-12)
    # the pole-preserving methods keep a subset of the original poles
    if method in POLE_METHODS:
        assert _close_to_any(poles, np.concatenate([case.stable_poles, case.unstable_poles]), 1e-7)
        assert res.index_poles is not None and res.index_poles.size == res.indices.size
    assert res.indices.size >= 1 and np.all(res.indices >= 0)


@pytest.mark.parametrize("method", METHODS)
@SETTINGS
@given(case=cases())
def test_full_order_leaves_the_frequency_response_unchanged(method: str, case: Case) -> None:
    red = reduce(case.sys, case.sys.nstates, method)
    g, h = _freqresp(case.sys, W), _freqresp(red, W)
    scale = np.max(np.abs(g), axis=(1, 2), keepdims=True)
    assert np.max(np.abs(g - h) / scale) < 1e-6


@SETTINGS
@given(case=cases(unstable=False), data=st.data())
def test_balanced_agrees_with_python_control_balred(case: Case, data: st.DataObject) -> None:
    r = data.draw(st.integers(1, case.sys.nstates), label="order")
    ours = reduce(case.sys, r, "balanced")
    theirs = control.balred(case.sys, r, method="truncate")
    g, h = _freqresp(ours, W), _freqresp(theirs, W)
    scale = np.max(np.abs(_freqresp(case.sys, W)))
    assert ours.nstates == theirs.nstates == r
    assert np.max(np.abs(g - h)) < 1e-6 * scale


def _hsv(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    T, Z = scipy.linalg.schur(A, output="real")
    S = controllability_factor(T, Z.T @ B)
    R = observability_factor(T, C @ Z)
    return scipy.linalg.svd(R @ S, compute_uv=False)


@SETTINGS
@given(case=cases(), data=st.data())
def test_hankel_error_equals_the_next_hankel_singular_value(
    case: Case, data: st.DataObject
) -> None:
    """Glover: ||G_s - G_r||_H = sigma_{r+1}, and it is the smallest possible (>= sigma_{r+1})."""
    dec = decompose(case.sys)
    n_s = dec.n_stable
    r = data.draw(st.integers(0, n_s - 1), label="stable order")
    res = reduce_detailed(case.sys, r + dec.n_unstable, "hankel")
    sigma = res.indices
    red = res.system
    As, Bs, Cs = red.A[:r, :r], red.B[:r], red.C[:, :r]
    A = scipy.linalg.block_diag(dec.stable.A, As)
    B = np.vstack([dec.stable.B, Bs])
    C = np.hstack([dec.stable.C, -Cs])
    err = _hsv(A, B, C)[0]
    assert err == pytest.approx(sigma[r], rel=1e-6, abs=1e-12 * sigma[0])
    # balanced truncation's Hankel error is never smaller
    bt = reduce(case.sys, r + dec.n_unstable, "balanced")
    Ab = scipy.linalg.block_diag(dec.stable.A, bt.A[:r, :r])
    err_bt = _hsv(Ab, np.vstack([dec.stable.B, bt.B[:r]]), np.hstack([dec.stable.C, -bt.C[:, :r]]))[
        0
    ]
    assert err_bt >= err * (1 - 1e-6)


@SETTINGS
@given(case=cases(), data=st.data())
def test_schur_method_agrees_with_balanced_truncation(case: Case, data: st.DataObject) -> None:
    n_u = case.unstable_poles.size
    order = data.draw(st.integers(n_u, case.sys.nstates), label="order")
    g, h = (
        _freqresp(reduce(case.sys, order, "schur"), W),
        _freqresp(reduce(case.sys, order, "balanced"), W),
    )
    scale = np.max(np.abs(_freqresp(case.sys, W)))
    assert np.max(np.abs(g - h)) < 1e-6 * scale


@SETTINGS
@given(case=cases(unstable=False), data=st.data())
def test_spa_matches_the_dc_gain(case: Case, data: st.DataObject) -> None:
    r = data.draw(st.integers(0, case.sys.nstates), label="order")
    red = reduce(case.sys, r, "spa")
    assert np.allclose(red(0), case.sys(0), rtol=1e-7, atol=1e-9)


@SETTINGS
@given(case=cases(siso=True, max_states=6))
def test_transfer_function_input(case: Case) -> None:
    """A TransferFunction is accepted (realised entry by entry) and reduced like the state space.

    SISO and at most 6 states by construction (the polynomial route is only trusted there), so
    every example asserts.
    """
    assert case.sys.ninputs == case.sys.noutputs == 1 and case.sys.nstates <= 6
    tf = control.ss2tf(case.sys)
    red_tf = reduce(tf, case.sys.nstates, "balanced")
    g, h = _freqresp(case.sys, W), _freqresp(red_tf, W)
    assert np.max(np.abs(g - h)) < 1e-6 * np.max(np.abs(g))


def test_mimo_transfer_function_is_realised_entry_by_entry() -> None:
    # every entry is coprime, so the entry-by-entry realisation is observable (DPP's step 2 needs
    # an observable stable part; a cancelling entry is tested in the test below)
    tf = control.tf(
        [[[1.0, 3.0], [3.0]], [[-1.0], [1.0, 0.0, 5.0]]],
        [[[1.0, 3.0, 2.0], [1.0, 4.0]], [[1.0, 1.0], [1.0, 2.0, 6.0]]],
    )
    res = reduce_detailed(tf, 6, "dpp")  # entry orders 2 + 1 + 1 + 2
    assert res.system.nstates == 6
    g = np.stack([np.atleast_2d(tf(1j * x)) for x in W])
    h = _freqresp(res.system, W)
    assert np.max(np.abs(g - h)) < 1e-9 * np.max(np.abs(g))


def test_dpp_with_an_unobservable_mode() -> None:
    """(s + 2) / ((s + 1)(s + 2)) realises to an unobservable mode at -2 (a singular Gramian).

    The paper's Step 2 needs an observable stable part (``T = U R^-1``). The closed form still
    realises the transfer function exactly, so the full order is exact; once the unobservable
    mode is removed (control.minreal) DPP returns exactly 1 / (s + 1).
    """
    tf = control.tf([1.0, 2.0], [1.0, 3.0, 2.0])
    full = reduce_detailed(tf, 2, "dpp")
    for w in (0.1, 1.0, 10.0):
        assert abs(full.system(1j * w).item() - 1 / (1j * w + 1)) < 1e-12
    res = reduce_detailed(control.minreal(control.ss(tf), verbose=False), 1, "dpp")
    np.testing.assert_allclose(np.linalg.eigvals(res.system.A), [-1.0], rtol=1e-12)
    for w in (0.1, 1.0, 10.0):
        assert abs(res.system(1j * w).item() - 1 / (1j * w + 1)) < 1e-12
    assert res.diagnostics["kept_residual"] < 1e-12


def _graded_gramian_system(n: int = 60) -> control.StateSpace:
    """A heat-equation-like system: its observability Gramian is numerically singular."""
    main = -2.0 * np.ones(n)
    off = np.ones(n - 1)
    A = (np.diag(main) + np.diag(off, 1) + np.diag(off, -1)) * (n + 1) ** 2
    B = np.zeros((n, 1))
    B[n // 3] = 1.0
    C = np.zeros((1, n))
    C[0, 2 * n // 3] = 1.0
    return control.ss(A, B, C, 0)


def test_dpp_step2_breakdown_is_detected_on_a_graded_gramian() -> None:
    """Through R^-1 (the Cholesky route, and dpp-real) step 2 breaks down, and says so."""
    from sbtwb_sim.reduction import dpp
    from sbtwb_sim.reduction.dpp import STEP2_RTOL

    sys = _graded_gramian_system()
    with pytest.raises(ReductionError, match="numerically unreliable") as info:
        reduce(sys, 6, "dpp-real")
    assert "balanced" in str(info.value)
    stable = decompose(sys).stable
    prepared = dpp.prepare(stable, route="cholesky")
    assert prepared.diagnostics["step2_residual"] > STEP2_RTOL
    with pytest.raises(ReductionError, match="numerically unreliable"):
        dpp.truncate(prepared, 60)
    # the same system reduces fine with balanced truncation
    assert reduce(sys, 6, "balanced").nstates == 6
    # a sound realisation passes the residual check by many orders of magnitude
    from sbtwb_sim import controllers

    res = reduce_detailed(controllers.load("paper_r15"), 5, "dpp-real")
    assert res.diagnostics["kept_residual"] < 1e-6 * STEP2_RTOL
    assert res.diagnostics["step2_residual"] < 1e-6 * STEP2_RTOL


def test_dpp_closed_form_reduces_the_graded_gramian_system() -> None:
    """The closed form needs no R^-1: DPP reduces it, keeps original poles, exact at full order."""
    sys = _graded_gramian_system()
    full = np.linalg.eigvals(sys.A)
    for r in (6, 20):
        res = reduce_detailed(sys, r, "dpp")
        poles = np.linalg.eigvals(res.system.A)
        assert _close_to_any(poles, full, 1e-9)
        assert res.diagnostics["kept_residual"] < 1e-12
    whole = reduce(sys, 60, "dpp")
    g, h = _freqresp(sys, W), _freqresp(whole, W)
    assert np.max(np.abs(g - h)) < 1e-8 * np.max(np.abs(g))
