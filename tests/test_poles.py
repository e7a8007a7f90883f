"""The one pole classifier: a defective cluster on the axis survives a change of coordinates."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.stats
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sbtwb_sim import controllers
from sbtwb_sim.poles import MARGINAL, STABLE, UNSTABLE, axis_band, classify
from sbtwb_sim.reduction import decompose

SETTINGS = settings(max_examples=40, deadline=2000, derandomize=True)


def _jordan_system(seed: int, t: float, n_stable: int, rhp: bool) -> tuple[np.ndarray, int]:
    """A Jordan block [[0, t], [0, 0]] beside stable (and one RHP) poles, random basis."""
    rng = np.random.default_rng(seed)
    stable = -rng.uniform(0.2, 80.0, n_stable)
    blocks = [np.array([[0.0, t], [0.0, 0.0]]), np.diag(stable)]
    if rhp:
        blocks.append(np.array([[rng.uniform(0.5, 20.0)]]))
    A = scipy.linalg.block_diag(*blocks)
    Q = scipy.stats.ortho_group.rvs(A.shape[0], random_state=seed)
    return Q @ A @ Q.T, n_stable


@SETTINGS
@given(
    seed=st.integers(0, 10_000),
    t=st.floats(0.1, 300.0),
    n_stable=st.integers(2, 14),
    rhp=st.booleans(),
)
@example(seed=3, t=300.0, n_stable=14, rhp=True)
def test_jordan_block_at_zero_is_marginal_in_any_coordinates(
    seed: int, t: float, n_stable: int, rhp: bool
) -> None:
    A, n_s = _jordan_system(seed, t, n_stable, rhp)
    ev = np.linalg.eigvals(A)
    labels, band = classify(ev)
    # round-off splits the double pole by ~sqrt(eps ||A||), far outside the simple band
    assert np.count_nonzero(labels == MARGINAL) == 2
    assert np.count_nonzero(labels == STABLE) == n_s
    assert np.count_nonzero(labels == UNSTABLE) == int(rhp)
    assert band.cluster < 0.2 * 0.2  # never near the slowest stable pole (>= 0.2)
    B = np.ones((A.shape[0], 1))
    dec = decompose(control.ss(A, B, B.T, 0))
    assert dec.n_unstable == 2 + int(rhp) and dec.n_stable == n_s


def test_eq7_split_in_random_orthogonal_coordinates() -> None:
    """The issue's case: in 20 orthogonal coordinates of R15 the split keeps 3 unstable poles."""
    r15 = controllers.load("paper_r15")
    A, B, C, D = (np.asarray(getattr(r15, k)) for k in "ABCD")
    for seed in range(20):
        Q = scipy.stats.ortho_group.rvs(15, random_state=seed)
        dec = decompose(control.ss(Q @ A @ Q.T, Q @ B, C @ Q.T, D))
        assert dec.n_unstable == 3, seed
        assert np.min(np.abs(dec.stable_poles + 0.20228)) < 1e-4


def test_simple_poles_near_the_axis_stay_stable() -> None:
    """An isolated slow pole inside the cluster band but outside the simple band is stable."""
    ev = np.array([-1e-5, -3.0, -2.0 + 40.0j, -2.0 - 40.0j, -100.0])
    labels, band = classify(ev)
    assert band.simple == pytest.approx(1e-6) and band.cluster > 1e-5
    assert list(labels) == [STABLE] * 5
    # the same pole beside a second one within the cluster band: a (split) cluster, marginal
    labels, _ = classify(np.append(ev, -1.2e-5))
    assert labels[0] == labels[-1] == MARGINAL


def test_band_scale() -> None:
    b = axis_band(np.array([-99.8, 10.3, 0.0]))
    assert b.scale == pytest.approx(99.8)
    assert b.simple == pytest.approx(99.8e-8)
    assert b.cluster == pytest.approx(100 * np.sqrt(np.finfo(float).eps) * 99.8)
