"""Input checks shared by every reduction method: one clear :class:`ReductionError` per problem."""

from __future__ import annotations

from typing import Any

import control
import numpy as np

from ..errors import ReductionError
from ..realization import realize_tf

__all__ = ["as_state_space", "check_order", "nearest_valid_orders"]


def _tf_to_ss(sys: control.TransferFunction) -> control.StateSpace:
    """Realise a transfer function entry by entry through :func:`realize_tf` (no companion forms).

    A MIMO transfer function becomes the block-diagonal collection of its entries' realisations,
    entry ``(i, j)`` driven by input ``j`` and feeding output ``i``.
    """
    p, m = sys.noutputs, sys.ninputs
    entries = []
    for i in range(p):
        for j in range(m):
            num = np.atleast_1d(np.asarray(sys.num[i][j], dtype=float))
            den = np.atleast_1d(np.asarray(sys.den[i][j], dtype=float))
            for name, coeffs in (("numerator", num), ("denominator", den)):
                if not np.all(np.isfinite(coeffs)):
                    raise ReductionError(
                        f"the {name} of entry ({i}, {j}) has non-finite coefficients",
                        key=name,
                        value=coeffs.tolist(),
                    )
            num_t, den_t = np.trim_zeros(num, "f"), np.trim_zeros(den, "f")
            if den_t.size == 0:
                raise ReductionError(
                    f"entry ({i}, {j}) has a zero denominator", key="denominator", value=0
                )
            if num_t.size > den_t.size:
                raise ReductionError(
                    f"improper transfer function: entry ({i}, {j}) has numerator degree "
                    f"{num_t.size - 1} > denominator degree {den_t.size - 1} (not representable in "
                    "state space)",
                    key="numerator",
                    value=num_t.tolist(),
                )
            entries.append((i, j, realize_tf(num_t, den_t)))
    n = sum(e.nstates for _, _, e in entries)
    A, B, C, D = np.zeros((n, n)), np.zeros((n, m)), np.zeros((p, n)), np.zeros((p, m))
    k = 0
    for i, j, e in entries:
        s = slice(k, k + e.nstates)
        A[s, s] = e.A
        B[s, j] = np.asarray(e.B).ravel()
        C[i, s] = np.asarray(e.C).ravel()
        D[i, j] = float(np.asarray(e.D).ravel()[0])
        k += e.nstates
    return control.ss(A, B, C, D)


def as_state_space(sys: Any) -> control.StateSpace:
    """Check a system and return it as a continuous-time ``control.StateSpace``.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous time. A transfer function is realised entry by entry through
        :func:`sbtwb_sim.realization.realize_tf` (cascade of sections, never a companion form).

    Raises
    ------
    ReductionError
        Not an LTI system, discrete time, non-finite entries, or an improper transfer function.
    """
    if isinstance(sys, control.TransferFunction):
        if not sys.isctime():
            raise ReductionError(
                "discrete-time systems are not supported (continuous time only)",
                key="dt",
                value=sys.dt,
            )
        ss = _tf_to_ss(sys)
    elif isinstance(sys, control.StateSpace):
        ss = sys
    else:
        raise ReductionError(
            "expected a control.StateSpace or control.TransferFunction",
            key="sys",
            value=type(sys).__name__,
        )
    if not ss.isctime():
        raise ReductionError(
            "discrete-time systems are not supported (continuous time only)", key="dt", value=ss.dt
        )
    for name in "ABCD":
        mat = np.asarray(getattr(ss, name), dtype=float)
        if not np.all(np.isfinite(mat)):
            bad = np.argwhere(~np.isfinite(mat))[0]
            raise ReductionError(
                f"the {name} matrix has non-finite entries (first at {tuple(int(i) for i in bad)})",
                key=name,
                value=float(mat[tuple(bad)]),
            )
    return control.ss(
        np.asarray(ss.A, dtype=float).reshape(ss.nstates, ss.nstates),
        np.asarray(ss.B, dtype=float).reshape(ss.nstates, ss.ninputs),
        np.asarray(ss.C, dtype=float).reshape(ss.noutputs, ss.nstates),
        np.asarray(ss.D, dtype=float).reshape(ss.noutputs, ss.ninputs),
    )


def nearest_valid_orders(valid: list[int], order: int) -> list[int]:
    """The valid orders just below and just above ``order`` (one or two of them)."""
    below = [v for v in valid if v < order]
    above = [v for v in valid if v > order]
    return ([max(below)] if below else []) + ([min(above)] if above else [])


def check_cut(sizes: list[int], r: int, n_unstable: int) -> list[int]:
    """Check that keeping the first ``r`` stable states of blocks ``sizes`` splits no pair.

    Parameters
    ----------
    sizes : list of int
        Sizes (1 or 2) of the stable part's diagonal blocks in the method's ranking order.
    r : int
        Number of stable states to keep.
    n_unstable : int
        Number of unstable states, to state the valid *total* orders.

    Returns
    -------
    list of int
        The valid numbers of kept stable states (0, then the cumulative block sizes).

    Raises
    ------
    ReductionError
        ``r`` falls inside a 2x2 block; the message names the nearest valid total orders.
    """
    cuts = [0, *np.cumsum(sizes).astype(int).tolist()]
    if r in cuts:
        return cuts
    near = nearest_valid_orders([c + n_unstable for c in cuts], r + n_unstable)
    raise ReductionError(
        f"this order would split a complex pole pair among the dominant poles; nearest valid "
        f"orders: {' or '.join(str(v) for v in near)}",
        key="order",
        value=r + n_unstable,
    )


def check_order(order: Any, n: int, n_unstable: int) -> int:
    """Check the requested total order against ``n`` states of which ``n_unstable`` are unstable.

    Raises
    ------
    ReductionError
        Not an integer, below the number of unstable poles, or above ``n``.
    """
    if isinstance(order, bool) or not isinstance(order, int | np.integer):
        raise ReductionError("the order must be an integer", key="order", value=order)
    order = int(order)
    if order > n:
        raise ReductionError(
            f"the order must not exceed the system's order n = {n}", key="order", value=order
        )
    if order < n_unstable:
        raise ReductionError(
            f"the order must be at least the number of unstable (or marginal) poles, {n_unstable}, "
            "which are kept exactly",
            key="order",
            value=order,
        )
    return order
