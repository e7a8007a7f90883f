"""The cached reductor: identical to the one-call form, every order from one decomposition."""

from __future__ import annotations

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import ReductionError
from sbtwb_sim.reduction import METHODS, Reductor, reduce, reduce_detailed

ORDERS = {"dpp": (3, 4, 6, 8), "dpp-front": (3, 5, 7), "dpp-real": (3, 5, 7), "modal": (3, 4, 6)}


@pytest.fixture(scope="module")
def r15() -> control.StateSpace:
    return controllers.load("paper_r15")


@pytest.mark.parametrize("method", METHODS)
def test_reductor_equals_reduce(r15: control.StateSpace, method: str) -> None:
    red = Reductor(r15, method=method)
    for r in ORDERS.get(method, (4, 5, 6, 9)):
        a, b = red.reduce(r), reduce(r15, r, method)
        for k in "ABCD":
            assert np.array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k))), (r, k)
    assert red.indices.size >= 1 and np.all(red.indices > 0)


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
        assert 0 < np.max(np.abs(g - h)) <= bound * (1 + 1e-6)
        # and never below the Hankel lower bound sigma_{r+1}
        assert np.max(np.abs(g - h)) >= red.indices[r] * (1 - 1e-3)
    assert red.error_bound(12) == pytest.approx(0.0, abs=1e-9)
    full = Reductor(r15, "balanced").indices
    np.testing.assert_allclose(full, reduce_detailed(r15, 4, "balanced").indices, rtol=1e-8)


def test_no_bound_for_pole_methods(r15: control.StateSpace) -> None:
    assert Reductor(r15, "dpp").error_bound(4) is None
    assert Reductor(r15, "modal").error_bound(5) is None


def test_reductor_errors(r15: control.StateSpace) -> None:
    with pytest.raises(ReductionError, match="unknown method"):
        Reductor(r15, method="nope")
    with pytest.raises(ReductionError, match="unknown option"):
        Reductor(r15, method="dpp", job="B")
    with pytest.raises(ReductionError, match="at least"):
        Reductor(r15, method="balanced").reduce(2)
