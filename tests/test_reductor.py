"""The cached reductors: the factory, independent references (python-control, SLICOT, the modal
sum), the error bounds, and that each decomposition is computed once."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.linalg
import slycot

from sbtwb_sim import controllers
from sbtwb_sim.errors import ReductionError
from sbtwb_sim.reduction import (
    METHODS,
    BalancedReductor,
    DPPFrontReductor,
    DPPRealReductor,
    DPPReductor,
    HankelReductor,
    ModalReductor,
    Reductor,
    SchurReductor,
    SPAReductor,
    balanced,
    dpp,
    modal,
    reduce,
    reduce_detailed,
    schur,
)

ORDERS = {"dpp": (3, 4, 6, 8), "dpp-front": (3, 5, 7), "dpp-real": (3, 5, 7), "modal": (3, 4, 6)}
CLASSES = {
    "dpp": DPPReductor,
    "dpp-front": DPPFrontReductor,
    "dpp-real": DPPRealReductor,
    "balanced": BalancedReductor,
    "spa": SPAReductor,
    "schur": SchurReductor,
    "hankel": HankelReductor,
    "modal": ModalReductor,
}
FREQS = np.logspace(-3, 4, 300)


@pytest.fixture(scope="module")
def r15() -> control.StateSpace:
    return controllers.load("paper_r15")


@pytest.fixture(scope="module")
def stable(r15: control.StateSpace) -> control.StateSpace:
    """Eq. (7)'s stable part (12 states), a stable system for python-control's balred."""
    return Reductor(r15, "balanced").decomposition.stable


@pytest.fixture(scope="module")
def mimo() -> control.StateSpace:
    """A stable 2-input, 3-output system of 16 states in random orthogonal coordinates."""
    rng = np.random.default_rng(3)
    poles = -(10.0 ** rng.uniform(-1, 2, 16))
    Q, _ = np.linalg.qr(rng.standard_normal((16, 16)))
    return control.ss(
        Q @ np.diag(poles) @ Q.T,
        rng.standard_normal((16, 2)),
        rng.standard_normal((3, 16)),
        np.zeros((3, 2)),
    )


def _matrices_close(a: control.StateSpace, b: control.StateSpace, rtol: float = 1e-12) -> None:
    for k in "ABC":
        x, y = np.asarray(getattr(a, k)), np.asarray(getattr(b, k))
        assert x.shape == y.shape, k
        if x.size:
            assert np.max(np.abs(x - y)) <= rtol * np.max(np.abs(y)), k


def _response(sys: control.StateSpace) -> np.ndarray:
    return np.array([np.asarray(sys(1j * w)) for w in FREQS])


@pytest.mark.parametrize("method", METHODS)
def test_the_factory_returns_the_methods_class(r15: control.StateSpace, method: str) -> None:
    red = Reductor(r15, method)
    assert type(red) is CLASSES[method] and red.method == method
    assert isinstance(CLASSES[method](r15), Reductor)
    with pytest.raises(ReductionError, match="method"):
        CLASSES[method](r15, "nope" if method != "nope" else "dpp")


@pytest.mark.parametrize("method", METHODS)
def test_a_reused_reductor_gives_what_a_fresh_one_gives(
    r15: control.StateSpace, method: str
) -> None:
    """Orders in any sequence from one cache equal each order from a new reductor."""
    red = Reductor(r15, method=method)
    orders = ORDERS.get(method, (4, 5, 6, 9))
    for r in (*orders[::-1], *orders):
        a, b = red.reduce(r), reduce(r15, r, method)
        for k in "ABCD":
            assert np.array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k))), (r, k)
    assert red.indices.size >= 1 and np.all(red.indices > 0)


@pytest.mark.parametrize("job", ["B", "N"])
@pytest.mark.parametrize("equil", ["N", "S"])
def test_balanced_equals_slicot_ab09ad(
    stable: control.StateSpace, mimo: control.StateSpace, job: str, equil: str
) -> None:
    """Every order equals SLICOT AB09AD called at that order (python-control's balred for
    the defaults). Truncating the full-order balanced realisation rounds differently from
    AB09AD's own projection at that order; on the random system, with small trailing Hankel
    singular values, that reaches 1e-12 of the largest entry at the highest orders. With
    ``job="N"`` slycot's AB09AD corrupts the heap from order 8 on (a slycot bug, the same with
    any caller), so that job is compared up to order 4 only."""
    for full, rtol in ((stable, 1e-12), (mimo, 1e-10)):
        red = BalancedReductor(full, job=job, equil=equil)
        sys = red.decomposition.stable
        n, m, p = sys.nstates, sys.ninputs, sys.noutputs
        A, B, C = (np.asarray(getattr(sys, k)) for k in "ABC")
        for r in range(1, n + 1 if job == "B" else 5):
            nr, Ar, Br, Cr, hsv = slycot.ab09ad(
                "C", job, equil, n, m, p, A.copy(), B.copy(), C.copy(), nr=r, tol=0.0
            )
            if nr < r:
                with pytest.raises(ReductionError, match="largest attainable order"):
                    red.reduce(r)
                continue
            _matrices_close(red.reduce(r), control.ss(Ar, Br, Cr, np.zeros((p, m))), rtol)
            if job == "B" and equil == "N":
                _matrices_close(red.reduce(r), control.balred(sys, r, method="truncate"), rtol)
        np.testing.assert_allclose(red.indices, hsv, rtol=1e-12, atol=1e-14 * hsv[0])


def test_spa_equals_python_control_matchdc(
    stable: control.StateSpace, mimo: control.StateSpace
) -> None:
    """Every order equals SLICOT AB09ND (python-control's balred) on the reductor's stable part
    (the realisation SLICOT is given matters: SPA amplifies rounding)."""
    for full in (stable, mimo):
        red = SPAReductor(full)
        sys = red.decomposition.stable
        for r in range(1, sys.nstates + 1):
            try:
                ref = control.balred(sys, r, method="matchdc")
            except Exception:
                continue
            if ref.nstates < r:
                continue
            got = red.reduce(r)
            _matrices_close(got, ref)
            D, D_ref = np.asarray(got.D), np.asarray(ref.D)
            assert np.max(np.abs(D - D_ref)) <= 1e-12 * max(1.0, np.max(np.abs(D_ref)))


def test_schur_and_balanced_have_balred_transfer_function(stable: control.StateSpace) -> None:
    sc, bt = SchurReductor(stable), BalancedReductor(stable)
    for r in (2, 4, 6, 8):
        ref = _response(control.balred(stable, r, method="truncate"))
        for red in (sc, bt):
            assert np.max(np.abs(_response(red.reduce(r)) - ref) / np.abs(ref)) < 1e-6


def _slicot_hsv(sys: control.StateSpace) -> np.ndarray:
    """The Hankel singular values by SLICOT AB09AD called directly."""
    n, m, p = sys.nstates, sys.ninputs, sys.noutputs
    A, B, C = (np.asarray(getattr(sys, k)) for k in "ABC")
    return slycot.ab09ad("C", "B", "N", n, m, p, A.copy(), B.copy(), C.copy(), nr=n, tol=0.0)[4]


def test_hankel_error_has_hankel_norm_sigma_next(stable: control.StateSpace) -> None:
    """Glover: ``||G - G_r||_H = sigma_{r+1}``, both from SLICOT AB09AD called directly."""
    sigma = _slicot_hsv(stable)
    red = HankelReductor(stable)
    np.testing.assert_allclose(red.indices, sigma, rtol=1e-12)
    for r in (1, 3, 5, 7):
        err = control.ss(stable) - red.reduce(r)
        with warnings.catch_warnings():  # the error system is not minimal
            warnings.simplefilter("ignore")
            assert _slicot_hsv(err)[0] == pytest.approx(sigma[r], rel=1e-6)


def test_modal_is_the_sum_of_the_most_dominant_modal_terms(stable: control.StateSpace) -> None:
    A, B, C = (np.asarray(getattr(stable, k)) for k in "ABC")
    lam, W, V = scipy.linalg.eig(A, left=True, right=True)
    residues = [
        np.outer(C @ V[:, i], W[:, i].conj() @ B) / (W[:, i].conj() @ V[:, i])
        for i in range(lam.size)
    ]
    dominance = np.array(
        [np.linalg.norm(R, 2) / abs(z.real) for R, z in zip(residues, lam, strict=True)]
    )
    red = ModalReductor(stable)
    for r in (1, 3, 5, 7):
        kept = np.argsort(-dominance, kind="stable")[:r]
        s = 1j * FREQS
        ref = sum(residues[i][0, 0] / (s - lam[i]) for i in kept)
        got = _response(red.reduce(r)).reshape(-1)
        np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-10 * np.max(np.abs(ref)))


@pytest.mark.parametrize("method", ["dpp", "dpp-front", "dpp-real", "modal"])
def test_pole_methods_keep_the_ranked_poles(r15: control.StateSpace, method: str) -> None:
    """The reduced poles are the unstable ones plus the leading ranked ones, from eigvals."""
    red = Reductor(r15, method)
    res = red.reduce_detailed(ORDERS[method][1])
    kept, states = [], 0
    for pole in res.index_poles:
        if states >= res.stable_order_kept:
            break
        kept += [pole] if pole.imag == 0 else [pole, pole.conjugate()]
        states += 1 if pole.imag == 0 else 2
    want = np.sort_complex(np.concatenate([kept, res.unstable_poles]))
    got = np.sort_complex(np.linalg.eigvals(np.asarray(res.system.A)))
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-9)


def test_error_bounds_against_python_control(r15: control.StateSpace) -> None:
    sigma = _slicot_hsv(Reductor(r15, "balanced").decomposition.stable)
    for method in METHODS:
        bounds = Reductor(r15, method).error_bounds()
        assert bounds.shape == (16,)
        if method in ("balanced", "spa", "schur", "hankel"):
            assert np.all(np.isnan(bounds[:3]))
            np.testing.assert_allclose(
                bounds[3:], [2 * sigma[k:].sum() for k in range(13)], rtol=1e-8, atol=1e-9
            )
        else:
            assert np.all(np.isnan(bounds))


def test_error_bound_holds_for_balanced(r15: control.StateSpace) -> None:
    """The bound 2 sum(discarded HSVs) against the computed error on a frequency grid."""
    stable = Reductor(r15, method="balanced").decomposition.stable  # bounded, 12 states
    red = Reductor(stable, method="balanced")
    w = np.logspace(-3, 4, 400)
    g = np.array([stable(1j * x).item() for x in w])
    for r in (1, 3, 5, 8):
        h = np.array([red.reduce(r)(1j * x).item() for x in w])
        bound = red.error_bound(r)
        assert bound is not None
        assert bound == red.error_bounds()[r]
        assert 0 < np.max(np.abs(g - h)) <= bound * (1 + 1e-6)
        # and never below the Hankel lower bound sigma_{r+1}
        assert np.max(np.abs(g - h)) >= red.indices[r] * (1 - 1e-3)
    assert red.error_bound(12) == pytest.approx(0.0, abs=1e-9)
    full = Reductor(r15, "balanced").indices
    np.testing.assert_allclose(full, reduce_detailed(r15, 4, "balanced").indices, rtol=1e-8)


def test_no_bound_for_pole_methods(r15: control.StateSpace) -> None:
    assert Reductor(r15, "dpp").error_bound(4) is None
    assert Reductor(r15, "modal").error_bound(5) is None


def _counting(monkeypatch: pytest.MonkeyPatch, module: object, name: str) -> list[int]:
    calls: list[int] = []
    original = getattr(module, name)

    def counted(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return calls


@pytest.mark.parametrize(
    ("method", "module", "name", "orders"),
    [
        ("balanced", balanced.slycot, "ab09ad", (4, 5, 6, 9, 12)),
        ("hankel", balanced.slycot, "ab09ad", (4, 5, 6, 9)),
        ("schur", schur, "unsorted_schur", (4, 5, 6, 9)),
        ("schur", schur, "controllability_factor", (4, 5, 6, 9)),
        ("modal", modal, "residue_indices", (3, 4, 6)),
        ("dpp", dpp, "prepare", (3, 4, 6, 8)),
    ],
)
def test_the_decomposition_is_computed_once(
    r15: control.StateSpace,
    monkeypatch: pytest.MonkeyPatch,
    method: str,
    module: object,
    name: str,
    orders: tuple[int, ...],
) -> None:
    calls = _counting(monkeypatch, module, name)
    red = Reductor(r15, method)
    for r in orders:
        red.reduce(r)
    red.indices  # noqa: B018
    red.error_bounds()
    assert len(calls) == 1


def test_spa_runs_slicot_once_per_order(
    r15: control.StateSpace, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = _counting(monkeypatch, balanced.slycot, "ab09nd")
    red = Reductor(r15, "spa")
    for r in (4, 5, 4, 5, 6):
        red.reduce(r)
    red.indices  # noqa: B018
    assert len(calls) == 3


def test_reductor_errors(r15: control.StateSpace) -> None:
    with pytest.raises(ReductionError, match="unknown method"):
        Reductor(r15, method="nope")
    with pytest.raises(ReductionError, match="unknown option"):
        Reductor(r15, method="dpp", job="B")
    with pytest.raises(ReductionError, match="at least"):
        Reductor(r15, method="balanced").reduce(2)
