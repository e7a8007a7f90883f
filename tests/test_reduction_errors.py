"""Bad inputs to the reduction module raise ReductionError (an InputError) with a clear message."""

from __future__ import annotations

import control
import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.errors import InputError, ReductionError
from sbtwb_sim.reduction import METHODS, reduce, reduce_detailed


@pytest.fixture(scope="module")
def r15() -> control.StateSpace:
    return controllers.load("paper_r15")


def _small() -> control.StateSpace:
    A = np.diag([-1.0, -2.0, 3.0])
    return control.ss(A, np.ones((3, 1)), np.ones((1, 3)), [[0.5]])


def test_reduction_error_is_an_input_error() -> None:
    assert issubclass(ReductionError, InputError)


def test_unknown_method_lists_the_methods() -> None:
    with pytest.raises(ReductionError) as info:
        reduce(_small(), 2, "balancmr")
    msg = str(info.value)
    assert "balancmr" in msg and all(m in msg for m in METHODS)


@pytest.mark.parametrize("method", METHODS)
def test_order_below_unstable_count(method: str) -> None:
    with pytest.raises(ReductionError, match=r"order = 0: .*unstable.*1"):
        reduce(_small(), 0, method)


@pytest.mark.parametrize("method", METHODS)
def test_order_above_n(method: str) -> None:
    with pytest.raises(ReductionError, match=r"order = 4: .*n = 3"):
        reduce(_small(), 4, method)


@pytest.mark.parametrize("order", [2.0, "2", True, None])
def test_order_must_be_an_integer(order: object) -> None:
    with pytest.raises(ReductionError, match="integer"):
        reduce(_small(), order, "dpp")  # type: ignore[arg-type]


def test_eq7_order_below_three(r15: control.StateSpace) -> None:
    with pytest.raises(ReductionError, match=r"order = 2: .*3"):
        reduce(r15, 2, "dpp")


@pytest.mark.parametrize("method", ["dpp", "modal"])
def test_pair_split_names_valid_orders_that_work(method: str) -> None:
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.0], [0.0, 0.0, -5.0]])
    sys = control.ss(A, [[1.0], [0.0], [0.01]], [[1.0, 1.0, 0.01]], [[0.0]])
    with pytest.raises(
        ReductionError, match=r"split a complex pole pair.*nearest valid orders: 0 or 2"
    ):
        reduce(sys, 1, method)
    assert reduce(sys, 2, method).nstates == 2
    assert reduce(sys, 0, method).nstates == 0


def test_non_finite_entries() -> None:
    bad = control.ss(np.diag([-1.0, -2.0]), [[1.0], [1.0]], [[1.0, 1.0]], [[0.0]])
    bad.A[1, 1] = np.nan
    with pytest.raises(ReductionError, match=r"non-finite"):
        reduce(bad, 1, "dpp")
    bad_tf = control.tf([1.0, np.inf], [1.0, 2.0, 1.0])
    with pytest.raises(ReductionError, match=r"non-finite"):
        reduce(bad_tf, 1, "balanced")


def test_improper_transfer_function() -> None:
    with pytest.raises(
        ReductionError, match=r"improper.*numerator degree 2 > denominator degree 1"
    ):
        reduce(control.tf([1.0, 2.0, 3.0], [1.0, 4.0]), 1, "dpp")


def test_discrete_time() -> None:
    with pytest.raises(ReductionError, match=r"discrete-time"):
        reduce(control.ss(np.diag([0.5]), [[1.0]], [[1.0]], [[0.0]], dt=0.1), 1, "dpp")
    with pytest.raises(ReductionError, match=r"discrete-time"):
        reduce(control.tf([1.0], [1.0, -0.5], dt=0.1), 1, "balanced")


def test_not_a_system() -> None:
    with pytest.raises(ReductionError, match=r"StateSpace or control.TransferFunction"):
        reduce(np.eye(2), 1, "dpp")


def test_unknown_option_and_bad_band() -> None:
    with pytest.raises(ReductionError, match=r"unknown option for method 'dpp'.*band"):
        reduce(_small(), 2, "dpp", job="B")
    with pytest.raises(ReductionError, match=r"band"):
        reduce(_small(), 2, "dpp", band=-1.0)
    with pytest.raises(ReductionError, match=r"job"):
        reduce(_small(), 2, "balanced", job="X")


def test_band_moves_poles_into_the_unstable_part() -> None:
    sys = control.ss(np.diag([-1e-4, -1.0, -2.0]), np.ones((3, 1)), np.ones((1, 3)), [[0.0]])
    assert reduce_detailed(sys, 1, "dpp").n_unstable == 0
    res = reduce_detailed(sys, 1, "dpp", band=1e-3)
    assert res.n_unstable == 1 and np.allclose(res.unstable_poles, [-1e-4])


def test_one_line_message_names_the_value(r15: control.StateSpace) -> None:
    with pytest.raises(ReductionError) as info:
        reduce(r15, 16, "balanced")
    assert (
        info.value.one_line() == "order = 16: the order must not exceed the system's order n = 15"
    )
