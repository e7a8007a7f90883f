"""The reduction module on the paper's controller, eq. (7), against Table II and Section V.C."""

from __future__ import annotations

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import ReductionError
from sbtwb_sim.reduction import (
    METHODS,
    Reductor,
    decompose,
    dpp_real,
    reduce,
    reduce_detailed,
)
from sbtwb_sim.reduction import dpp as dpp_module

TOLERANCE = 0.05  # the acceptance criterion: every printed non-zero coefficient within 5 %
NUMERICAL_ZERO = 1e-6  # |c| < 1e-6 * max|c| of its (printed) polynomial is round-off
FREQS = np.logspace(-2, 3, 120)


@pytest.fixture(scope="module")
def r15() -> control.StateSpace:
    return controllers.load("paper_r15")


def _monic_coefficients(sys: control.StateSpace) -> tuple[np.ndarray, np.ndarray]:
    """TF coefficients of a low-order SISO result, denominator monic (for comparison only)."""
    tf = control.ss2tf(sys)
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.asarray(tf.den[0][0], dtype=float)
    return num / den[0], den / den[0]


def _deviations(
    computed: np.ndarray, printed: np.ndarray
) -> list[tuple[float, float, float | None]]:
    """(printed, computed, relative deviation or None for a numerical zero) per coefficient."""
    assert computed.size == printed.size, (computed, printed)
    scale = np.max(np.abs(printed))
    rows = []
    for c, p in zip(computed, printed, strict=True):
        rel = None if abs(p) < NUMERICAL_ZERO * scale else abs(c - p) / abs(p)
        rows.append((float(p), float(c), rel))
    return rows


def _check_table_ii(sys: control.StateSpace, name: str) -> None:
    spec = controllers.load_spec(name)
    den_p = np.asarray(spec.data["den"], dtype=float)
    num_p = np.trim_zeros(np.asarray(spec.data["num"], dtype=float), "f") / den_p[0]
    den_p = den_p / den_p[0]
    num_c, den_c = _monic_coefficients(sys)
    bad = []
    for label, c, p in (("num", num_c, num_p), ("den", den_c, den_p)):
        for k, (pp, cc, rel) in enumerate(_deviations(c, p)):
            if rel is not None and rel > TOLERANCE:
                bad.append(f"{label}[{k}]: printed {pp:.4g}, computed {cc:.4g} ({100 * rel:.1f} %)")
    assert not bad, "; ".join(bad)


def test_decomposition_of_eq7(r15: control.StateSpace) -> None:
    dec = decompose(r15)
    unstable = np.sort(dec.unstable_poles.real)
    assert dec.n_unstable == 3 and dec.n_stable == 12
    # the double pole at the origin (0 and -7e-15) and the RHP pole near +10.31 are kept
    assert np.all(np.abs(unstable[:2]) < 1e-12)
    assert unstable[2] == pytest.approx(10.3127, abs=1e-3)
    # the slowest genuine mode stays in the stable part
    assert np.min(np.abs(dec.stable_poles + 0.20228)) < 1e-4
    # the split is exact: stable + unstable + D = the original
    s = 1j * FREQS
    total = dec.stable(s) + dec.unstable(s) + dec.D[0, 0]
    assert np.max(np.abs(total - r15(s)) / np.abs(r15(s))) < 1e-7


def test_dpp_order_3_reproduces_table_ii(r15: control.StateSpace) -> None:
    _check_table_ii(reduce(r15, 3, "dpp"), "paper_dpp3")


def test_dpp_order_4_reproduces_table_ii(r15: control.StateSpace) -> None:
    _check_table_ii(reduce(r15, 4, "dpp"), "paper_dpp4")


def test_dpp_order_5_reproduces_table_ii(r15: control.StateSpace) -> None:
    _check_table_ii(reduce(r15, 5, "dpp"), "paper_dpp5")


def test_given_coordinates_keep_the_cascade_order(r15: control.StateSpace) -> None:
    """``coordinates="given"``: zgees on Step 1's real Schur form of the cascade of eq. (7).

    The diagnostic keeps the starting order of the caller's realisation visible: zgees on that
    structured matrix returns -35.3 first (not -99.8), Step 3 then ranks -35.3 first, order 4
    misses Table II and order 5 would split the pair -8.40 +- 1.22j ranked second.
    """
    red = Reductor(r15, "dpp", coordinates="given")
    o = red.ordering
    assert o.coordinates == "given"
    assert o.start_poles[0].real == pytest.approx(-35.293, abs=1e-2)
    assert o.poles[0].real == pytest.approx(-35.293, abs=1e-2)
    assert o.poles[1] == pytest.approx(-8.398 + 1.222j, abs=1e-2)
    with pytest.raises(AssertionError):
        _check_table_ii(red.reduce(4), "paper_dpp4")
    with pytest.raises(ReductionError, match=r"nearest valid orders: 4 or 6"):
        red.reduce(5)


def test_hessenberg_coordinates_rank_the_table_ii_poles_first(r15: control.StateSpace) -> None:
    """The default: zgees on the controller-Hessenberg form returns -99.8, -35.3 first.

    Table II keeps -99.8 at order 4 and -99.8, -35.3 at order 5 (the printed coefficients'
    poles, :func:`test_table_ii_is_the_triangular_truncation_of_its_poles`).
    """
    o = Reductor(r15, "dpp").ordering
    assert o.coordinates == "hessenberg"
    np.testing.assert_allclose(o.start_poles[:2].real, [-99.808, -35.293], rtol=1e-4)
    np.testing.assert_allclose(o.poles[:3].real, [-99.808, -35.293, -0.20228], rtol=1e-4)


def _with_unstable(r15: control.StateSpace, red: object) -> control.StateSpace:
    dec = decompose(r15)
    nr, nu = red.A.shape[0], dec.n_unstable  # type: ignore[attr-defined]
    A = np.block([[red.A, np.zeros((nr, nu))], [np.zeros((nu, nr)), dec.unstable.A]])  # type: ignore[attr-defined]
    B = np.vstack([red.B, dec.unstable.B])  # type: ignore[attr-defined]
    C = np.hstack([red.C, dec.unstable.C])  # type: ignore[attr-defined]
    return control.ss(A, B, C, dec.D)


@pytest.mark.parametrize("order", [3, 4, 5])
def test_dpp_from_a_dense_stable_realisation_reproduces_table_ii(
    r15: control.StateSpace, order: int
) -> None:
    """The issue's measurement: zgees on a *dense* realisation of the same stable part.

    The stable part's transfer function realised by ``realize_tf`` (cascade of sections) is a
    dense matrix; ``zgees`` returns its poles starting -99.8, -35.3 (the QR algorithm's order,
    nothing sorted). With that starting order Step 3 ranks -99.8, -35.3, -0.202 first and the
    result reproduces Table II at orders 3, 4 and 5.
    """
    from sbtwb_sim.realization import realize_tf

    stable = decompose(r15).stable
    tf = control.ss2tf(stable)
    dense = realize_tf(np.asarray(tf.num[0][0]), np.asarray(tf.den[0][0]))
    o = dpp_module.prepare(dense)
    assert o.start_poles[0].real == pytest.approx(-99.808, abs=1e-2)
    np.testing.assert_allclose(o.poles[:3].real, [-99.808, -35.293, -0.20228], rtol=1e-4)
    red = dpp_module.truncate(o, order - 3, n_unstable=3)
    _check_table_ii(_with_unstable(r15, red), f"paper_dpp{order}")


@pytest.mark.parametrize(
    ("name", "kept"), [("paper_dpp4", [-99.80835]), ("paper_dpp5", [-99.80835, -35.29302])]
)
def test_table_ii_is_the_triangular_truncation_of_its_poles(
    r15: control.StateSpace, name: str, kept: list[float]
) -> None:
    """Steps 2 and 4 reproduce Table II once step 3 picks the poles the paper's table shows."""
    dec = decompose(r15)
    red = dpp_module.truncate_keeping(dec.stable, np.array(kept), tol=1e-5)
    assert red.A.shape[0] == len(kept)
    nr, nu = red.A.shape[0], dec.n_unstable
    A = np.block([[red.A, np.zeros((nr, nu))], [np.zeros((nu, nr)), dec.unstable.A]])
    sys = control.ss(
        A, np.vstack([red.B, dec.unstable.B]), np.hstack([red.C, dec.unstable.C]), dec.D
    )
    _check_table_ii(sys, name)


def test_dpp_indices_of_every_pole(r15: control.StateSpace) -> None:
    res = reduce_detailed(r15, 3, "dpp")
    assert res.index_name == "H-infinity dominance index"
    assert res.index_poles is not None and res.indices.size == res.index_poles.size == 8
    assert np.all(res.index_poles.imag >= 0)
    # every stable pole appears once (pairs once)
    stable = res.decomposition.stable_poles
    expected = np.sort_complex(stable[stable.imag >= 0])
    assert np.allclose(np.sort_complex(res.index_poles), expected, atol=1e-8)
    assert np.all(res.indices > 0)


def test_dpp_poles_are_original_poles(r15: control.StateSpace) -> None:
    full = np.linalg.eigvals(r15.A)
    for order in (3, 4, 6, 8):
        poles = np.linalg.eigvals(reduce(r15, order, "dpp").A)
        assert all(np.min(np.abs(full - p)) < 1e-8 * max(1, abs(p)) for p in poles)


def test_pair_split_error_names_valid_orders(r15: control.StateSpace) -> None:
    # Step 3 ranks -99.8, -35.3, -0.202 (Table II's orders 3 to 5), then a pair: 7 splits it
    with pytest.raises(ReductionError, match=r"nearest valid orders: 6 or 8"):
        reduce(r15, 7, "dpp")
    with pytest.raises(ReductionError, match=r"nearest valid orders: 3 or 5"):
        reduce(r15, 4, "dpp-real")


def test_balanced_and_schur_agree_on_eq7(r15: control.StateSpace) -> None:
    s = 1j * FREQS
    for order in (4, 5, 6):
        bt = reduce(r15, order, "balanced")
        sc = reduce(r15, order, "schur")
        bf = reduce(r15, order, "balanced", job="N")
        ref = bt(s)
        assert np.max(np.abs(sc(s) - ref) / np.abs(ref)) < 1e-6
        assert np.max(np.abs(bf(s) - ref) / np.abs(ref)) < 1e-6


@pytest.mark.parametrize("method", METHODS)
def test_every_method_keeps_the_unstable_part_of_eq7(r15: control.StateSpace, method: str) -> None:
    order = {"dpp": 4, "dpp-front": 5, "dpp-real": 5}.get(method, 4)
    res = reduce_detailed(r15, order, method)
    poles = np.linalg.eigvals(res.system.A)
    for p in res.unstable_poles:
        assert np.min(np.abs(poles - p)) < 1e-9 * max(1.0, abs(p))
    assert res.system.nstates == order


def test_vectorised_block_indices_match_the_definition() -> None:
    rng = np.random.default_rng(3)
    A = np.triu(rng.standard_normal((7, 7)))
    A[np.diag_indices(7)] = -np.abs(np.diag(A)) - 0.1
    A[3, 2] = -0.7  # a 2x2 block at rows 2, 3
    A[6, 5] = 1.3  # and one at rows 5, 6
    B, C = rng.standard_normal((7, 3)), rng.standard_normal((2, 7))
    starts, sizes = np.array([0, 1, 2, 4, 5]), np.array([1, 1, 2, 1, 2])
    got = dpp_real.block_indices(A, B, C, starts, sizes)
    for k, (i, z) in enumerate(zip(starts, sizes, strict=True)):
        cb = C[:, i : i + z] @ B[i : i + z, :]
        re = np.trace(A[i : i + z, i : i + z]) / z
        assert got[k] == pytest.approx(np.linalg.norm(cb, 2) / abs(re), rel=1e-12)


def _orthogonal(sys: control.StateSpace, seed: int) -> control.StateSpace:
    import scipy.stats

    Q = scipy.stats.ortho_group.rvs(sys.nstates, random_state=seed)
    A, B, C, D = (np.asarray(getattr(sys, k)) for k in "ABCD")
    return control.ss(Q @ A @ Q.T, Q @ B, C @ Q.T, D)


def _max_rel(a: control.StateSpace, b: control.StateSpace) -> float:
    s = 1j * FREQS
    return float(np.max(np.abs(a(s) - b(s)) / np.abs(b(s))))


@pytest.mark.parametrize("seed", [0, 7, 19])
@pytest.mark.parametrize("order", [3, 4, 5])
def test_dpp_in_random_orthogonal_coordinates_reproduces_table_ii(
    r15: control.StateSpace, seed: int, order: int
) -> None:
    """In random orthogonal coordinates (``scipy.stats.ortho_group``) DPP still gives Table II."""
    _check_table_ii(reduce(_orthogonal(r15, seed), order, "dpp"), f"paper_dpp{order}")


def _check_invariance(r15: control.StateSpace, seed: int) -> None:
    """DPP in random orthogonal coordinates gives the transfer function of the original ones.

    Theory: every step (Step 1's split, the controller-Hessenberg form, zgees, ztrexc, Step 4) is
    invariant under an orthogonal change of the input's coordinates, so only round-off differs.
    The yardstick for that round-off is balanced truncation, invariant in theory by another
    route (SLICOT AB09AD): DPP may differ by at most 10 times what it shows at the same order
    (both inherit Step 1's round-off, dominated by the double pole at 0 splitting to about
    +-1e-6), and by at most 1e-6 in any case.
    """
    sys = _orthogonal(r15, seed)
    for order in (3, 4, 5, 6):
        diff = _max_rel(reduce(sys, order, "dpp"), reduce(r15, order, "dpp"))
        floor = _max_rel(reduce(sys, order, "balanced"), reduce(r15, order, "balanced"))
        assert diff <= max(10.0 * floor, 1e-12) and diff < 1e-6, (order, diff, floor)


@pytest.mark.parametrize("seed", [0, 11])
def test_dpp_is_invariant_under_orthogonal_coordinates(r15: control.StateSpace, seed: int) -> None:
    _check_invariance(r15, seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(20))
def test_dpp_is_invariant_under_orthogonal_coordinates_all_seeds(
    r15: control.StateSpace, seed: int
) -> None:
    """The issue's protocol: ``ortho_group`` seeds 0-19."""
    _check_invariance(r15, seed)
