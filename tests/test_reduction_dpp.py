"""DPP as printed (complex Schur form): Step 2's routes, Step 3's indices, Step 4's real result."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

from sbtwb_sim import controllers
from sbtwb_sim.errors import ReductionError
from sbtwb_sim.reduction import decompose, dpp, reduce, reduce_detailed

W = np.logspace(-2, 3, 60)


def _random_siso(n: int, seed: int, outputs: int = 1, inputs: int = 1) -> control.StateSpace:
    rng = np.random.default_rng(seed)
    blocks = []
    k = 0
    while k < n:
        if n - k >= 2 and rng.random() < 0.5:
            a, w = rng.uniform(0.3, 5.0), rng.uniform(0.5, 8.0)
            blocks.append(np.array([[-a, w], [-w, -a]]))
            k += 2
        else:
            blocks.append(np.array([[-rng.uniform(0.3, 20.0)]]))
            k += 1
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = Q @ scipy.linalg.block_diag(*blocks) @ Q.T
    return control.ss(
        A,
        rng.standard_normal((n, inputs)),
        rng.standard_normal((outputs, n)),
        np.zeros((outputs, inputs)),
    )


@pytest.fixture(scope="module")
def r15() -> control.StateSpace:
    return controllers.load("paper_r15")


@pytest.fixture(scope="module")
def stable(r15: control.StateSpace) -> control.StateSpace:
    return decompose(r15).stable


def _freq(sys: control.StateSpace) -> np.ndarray:
    return np.array([np.atleast_2d(sys(1j * w)) for w in W])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_closed_form_and_cholesky_routes_agree(seed: int) -> None:
    """Two computations of Step 2 give the same realisation up to a diagonal unitary."""
    sys = _random_siso(9, seed)
    T, Bs, Cs = dpp._real_schur(decompose(sys).stable)
    A1, B1, C1, *_ = dpp.complex_realisation(T, Bs, Cs, "closed-form")
    A2, B2, C2, *_ = dpp.complex_realisation(T, Bs, Cs, "cholesky")
    np.testing.assert_allclose(np.abs(A1), np.abs(A2), rtol=1e-8, atol=1e-9 * np.abs(A1).max())
    np.testing.assert_allclose(np.abs(C1), np.abs(C2), rtol=1e-8)
    np.testing.assert_allclose(np.abs(B1), np.abs(B2), rtol=1e-7, atol=1e-10 * np.abs(B1).max())
    # output normal, upper triangular, C follows from the poles: |c_i|^2 = 2 |Re lambda_i|
    for A, C in ((A1, C1), (A2, C2)):
        assert np.allclose(np.tril(A, -1), 0.0)
        assert dpp.output_normal_residual(A, C) < 1e-10
        np.testing.assert_allclose(np.abs(C[0]) ** 2, 2 * np.abs(np.diag(A).real), rtol=1e-10)


@pytest.mark.parametrize("route", ["closed-form", "recursive", "cholesky"])
def test_realisation_keeps_the_transfer_function(stable: control.StateSpace, route: str) -> None:
    T, Bs, Cs = dpp._real_schur(stable)
    A, B, C, *_ = dpp.complex_realisation(T, Bs, Cs, route)
    g = np.array([stable(1j * w).item() for w in W])
    h = np.array([(C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B)).item() for w in W])
    assert np.max(np.abs(g - h) / np.abs(g)) < 1e-9


def test_front_index_is_twice_the_gain_at_the_mirrored_pole(stable: control.StateSpace) -> None:
    """Theory: at the front of an output-normal SISO realisation, R = 2 |G(-conj(lambda))|."""
    T, Bs, Cs = dpp._real_schur(stable)
    A, B, C, *_ = dpp.complex_realisation(T, Bs, Cs)
    got = dpp.front_indices(A, B, C)
    lam = np.diag(A)
    expected = [2 * abs(stable(-np.conj(z)).item()) for z in lam]
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    # and the index at position 0 is the front index of the pole there
    assert abs(C[0, 0]) * abs(B[0, 0]) / abs(lam[0].real) == pytest.approx(got[0], rel=1e-12)


def test_step3_puts_each_conjugate_right_behind_its_pole(stable: control.StateSpace) -> None:
    for variant in dpp.VARIANTS:
        o = dpp.prepare(stable, variant)
        d = np.diag(o.A)
        i = 0
        for size, pole in zip(o.sizes, o.poles, strict=True):
            assert abs(d[i] - pole) < 1e-9 or abs(d[i] - np.conj(pole)) < 1e-9
            if size == 2:
                assert abs(d[i + 1] - np.conj(d[i])) < 1e-9 * abs(d[i])
            i += size
        assert dpp.output_normal_residual(o.A, o.C) < 1e-12


def _complex_tf(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of C (sI - A)^-1 B (SISO): den = det(sI - A), num = det(sI - A + BC) - den."""
    den = np.poly(A)
    num = np.poly(A - B @ C) - den
    return num, den


@pytest.mark.parametrize("r", [1, 2, 3, 5, 7])
def test_reduced_transfer_function_is_real(stable: control.StateSpace, r: int) -> None:
    """The kept poles are closed under conjugation: the complex truncation's TF is real."""
    o = dpp.prepare(stable)
    if r not in o.cuts:
        with pytest.raises(ReductionError, match="nearest valid orders"):
            dpp.truncate(o, r)
        return
    num, den = _complex_tf(o.A[:r, :r], o.B[:r], o.C[:, :r])
    assert np.max(np.abs(num.imag)) <= 1e-10 * np.max(np.abs(num))
    assert np.max(np.abs(den.imag)) <= 1e-10 * np.max(np.abs(den))
    # the real system returned has the same transfer function
    red = dpp.truncate(o, r)
    assert np.isrealobj(red.A) and np.isrealobj(red.B) and np.isrealobj(red.C)
    real = control.ss(red.A, red.B, red.C, 0)
    g = np.array([real(1j * w).item() for w in W])
    h = np.array([np.polyval(num, 1j * w) / np.polyval(den, 1j * w) for w in W])
    assert np.max(np.abs(g - h) / np.abs(h)) < 1e-9


def test_order_would_split_a_pair_names_valid_orders(r15: control.StateSpace) -> None:
    o = reduce_detailed(r15, 3, "dpp")
    sizes = [1 if p.imag == 0 else 2 for p in o.index_poles]
    k = sizes.index(2)  # the first pair: its first pole alone is not a valid order
    cut = 3 + sum(sizes[:k])
    with pytest.raises(ReductionError, match=rf"nearest valid orders: {cut} or {cut + 2}"):
        reduce(r15, cut + 1, "dpp")
    # in the given (cascade) coordinates the pair -8.40 +- 1.22j ranks second: 5 splits it
    with pytest.raises(ReductionError, match=r"nearest valid orders: 4 or 6"):
        reduce(r15, 5, "dpp", coordinates="given")


def test_dpp_real_pair_split(r15: control.StateSpace) -> None:
    with pytest.raises(ReductionError, match=r"nearest valid orders: 3 or 5"):
        reduce(r15, 4, "dpp-real")


@pytest.mark.parametrize("method", ["dpp", "dpp-front"])
def test_poles_are_original_poles(r15: control.StateSpace, method: str) -> None:
    full = np.linalg.eigvals(r15.A)
    for order in (3, 4, 7, 9):
        try:
            sys = reduce(r15, order, method)
        except ReductionError:
            continue
        poles = np.linalg.eigvals(sys.A)
        assert all(np.min(np.abs(full - p)) < 1e-8 * max(1, abs(p)) for p in poles)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recursive_and_cholesky_routes_agree(seed: int) -> None:
    """Several outputs, a well-conditioned Gramian: the column-by-column route and T = U R^-1
    give the same realisation up to a diagonal unitary (|A|, |B|, |C| and the indices)."""
    sys = _random_siso(9, seed, outputs=3, inputs=2)
    T, Bs, Cs = dpp._real_schur(decompose(sys).stable)
    A1, B1, C1, *_ = dpp.complex_realisation(T, Bs, Cs, "recursive")
    A2, B2, C2, _r, diag, _R = dpp.complex_realisation(T, Bs, Cs, "cholesky")
    assert diag["step2_residual"] < 1e-10  # the reference is sound here
    for x, y in ((A1, A2), (B1, B2), (C1, C2)):
        np.testing.assert_allclose(np.abs(x), np.abs(y), rtol=1e-7, atol=1e-9 * np.abs(y).max())


def test_recursive_route_satisfies_its_equations() -> None:
    """X Delta = A X, C X = C_s W and A + A^H + C^H C = 0, to round-off (several outputs)."""
    sys = _random_siso(12, 8, outputs=2, inputs=2)
    T, _Bs, Cs = dpp._real_schur(decompose(sys).stable)
    Delta, W = scipy.linalg.schur(T.astype(complex), output="complex")
    Delta = np.triu(Delta)
    A, C, X = dpp._recursive(Delta, Cs @ W)
    assert dpp.output_normal_residual(A, C) < 1e-14
    assert np.linalg.norm(X @ Delta - A @ X) < 1e-13 * np.linalg.norm(X) * np.linalg.norm(Delta)
    assert np.linalg.norm(C @ X - Cs @ W) < 1e-13 * np.linalg.norm(Cs)
    # X is the Cholesky factor of the Gramian of (Delta, Cs W) (up to a diagonal unitary)
    R = dpp.observability_factor(T, Cs)
    np.testing.assert_allclose(X.conj().T @ X, (R @ W).conj().T @ (R @ W), atol=1e-10)


def test_mimo_uses_the_recursive_route_and_stays_real() -> None:
    sys = _random_siso(8, 4, outputs=2, inputs=2)
    res = reduce_detailed(sys, 8, "dpp")
    g, h = _freq(sys), _freq(res.system)
    assert np.max(np.abs(g - h)) < 1e-8 * np.max(np.abs(g))
    o = dpp.prepare(decompose(sys).stable)
    assert o.route == "recursive"
    for r in o.cuts[1:-1]:
        red = dpp.truncate(o, r)
        num = control.ss(red.A, red.B, red.C, np.zeros((2, 2)))
        assert num.nstates == r
        poles = np.linalg.eigvals(red.A)
        assert np.allclose(
            np.sort_complex(poles),
            np.sort_complex(
                np.concatenate(
                    [
                        [p] if s == 1 else [p, np.conj(p)]
                        for s, p in zip(o.sizes[: o.cuts.index(r)], o.poles, strict=False)
                    ]
                )
            ),
            atol=1e-8,
        )


def test_start_order_changes_the_first_pick_not_the_poles(stable: control.StateSpace) -> None:
    """Random starting orders (ztrexc moves) keep the realisation; only the ranking moves."""
    picks = set()
    for seed in range(8):
        perm = np.random.default_rng(seed).permutation(stable.nstates)
        o = dpp.prepare(stable, start=perm)
        assert dpp.output_normal_residual(o.A, o.C) < 1e-12
        picks.add(round(o.poles[0].real, 3))
        # dpp-front does not depend on the starting order
        f = dpp.prepare(stable, "front", start=perm)
        assert f.poles[0] == pytest.approx(-0.20228, abs=1e-4)
    assert len(picks) > 1


def test_front_indices_with_a_repeated_pole() -> None:
    """An exactly repeated pole (defective): the literal ztrexc move gives the front index."""
    A = np.array([[-1.0, 2.0, 0.5], [0.0, -1.0, 1.0], [0.0, 0.0, -3.0]], dtype=complex)
    B = np.array([[1.0], [2.0], [3.0]], dtype=complex)
    C = np.array([[1.0, -1.0, 0.5]], dtype=complex)
    got = dpp.front_indices(A, B, C)
    assert np.all(np.isfinite(got))
    # position 0 is at the front already: its index is |c_0| |b_0| / |Re lambda_0|
    assert got[0] == pytest.approx(1.0 * 1.0 / 1.0)


def _rotated(sys: control.StateSpace, seed: int) -> control.StateSpace:
    P, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((sys.nstates,) * 2))
    return control.ss(P.T @ sys.A @ P, P.T @ sys.B, sys.C @ P, sys.D)


@pytest.mark.parametrize("seed", [0, 1])
def test_controller_hessenberg_form(seed: int) -> None:
    """``U`` orthogonal with first column ``b / ||b||``, ``H = U^T A U`` upper Hessenberg, and
    the same ``H`` up to signs in rotated coordinates (Krylov basis, Gram-Schmidt)."""
    sys = _random_siso(9, seed, inputs=2)
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    H, U = dpp.controller_hessenberg(A, B)
    np.testing.assert_allclose(U.T @ U, np.eye(9), atol=1e-13)
    np.testing.assert_allclose(np.abs(U[:, 0]), np.abs(B[:, 0]) / np.linalg.norm(B[:, 0]))
    np.testing.assert_allclose(U.T @ A @ U, H, atol=1e-12 * np.abs(A).max())
    assert not np.any(np.tril(H, -2))
    rot = _rotated(sys, seed + 10)
    H2, _u2 = dpp.controller_hessenberg(np.asarray(rot.A), np.asarray(rot.B))
    np.testing.assert_allclose(np.abs(H2), np.abs(H), atol=1e-10 * np.abs(H).max())


@pytest.mark.parametrize("outputs", [1, 2])
def test_dpp_does_not_depend_on_orthogonal_coordinates(outputs: int) -> None:
    """Both default routes (closed form, recursive) give one transfer function in rotated
    coordinates."""
    sys = _random_siso(9, 5, outputs=outputs, inputs=2)
    rot = _rotated(sys, 3)
    o = dpp.prepare(decompose(sys).stable)
    assert o.route == ("closed-form" if outputs == 1 else "recursive")
    for r in o.cuts[1:-1]:
        a, b = _freq(reduce(sys, r, "dpp")), _freq(reduce(rot, r, "dpp"))
        assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b)), r


def test_hessenberg_and_given_coordinates_agree_at_full_order(r15: control.StateSpace) -> None:
    a = reduce(r15, 15, "dpp")
    b = reduce(r15, 15, "dpp", coordinates="given")
    assert np.max(np.abs(_freq(a) - _freq(r15))) < 1e-8 * np.max(np.abs(_freq(r15)))
    assert np.max(np.abs(_freq(b) - _freq(r15))) < 1e-8 * np.max(np.abs(_freq(r15)))


def test_unknown_coordinates_is_an_error(r15: control.StateSpace) -> None:
    with pytest.raises(ReductionError, match="coordinates"):
        reduce(r15, 4, "dpp", coordinates="balanced")
