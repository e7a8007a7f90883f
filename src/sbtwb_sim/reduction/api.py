"""``reduce`` and ``reduce_detailed``: decompose, reduce the stable part, add the rest back."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import control
import numpy as np

from ..errors import ReductionError
from . import balanced, dpp, dpp_real, hankel, modal, schur
from .checks import check_order
from .decomposition import DEFAULT_BAND, decompose
from .result import ReductionResult, StableReduction

__all__ = ["METHODS", "reduce", "reduce_detailed"]

METHODS = ("dpp", "dpp-front", "dpp-real", "balanced", "spa", "schur", "hankel", "modal")

# method -> (function(stable, r, n_unstable=..., **options) -> StableReduction, allowed options)
_DISPATCH: dict[str, tuple[Callable[..., StableReduction], tuple[str, ...]]] = {
    "dpp": (dpp.reduce_stable, ()),
    "dpp-front": (dpp.reduce_front, ()),
    "dpp-real": (dpp_real.reduce_stable, ()),
    "balanced": (balanced.reduce_balanced, ("job", "equil")),
    "spa": (balanced.reduce_spa, ("job", "equil")),
    "schur": (schur.reduce_stable, ()),
    "hankel": (hankel.reduce_stable, ()),
    "modal": (modal.reduce_stable, ()),
}


def reduce_detailed(sys: Any, order: int, method: str = "dpp", **options: Any) -> ReductionResult:
    """Reduce a system to ``order`` states, unstable part included, and say how.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous time, SISO or MIMO.
    order : int
        Order of the whole reduced system (as in Table II): the ``n_u`` unstable (and marginal)
        poles are kept exactly, so ``n_u <= order <= n``.
    method : str
        One of :data:`METHODS`: ``"dpp"`` (the paper's dominant-pole-preserving reduction as
        printed: complex Schur form, one index per pole at its current position),
        ``"dpp-front"`` (the same with each index evaluated as if the pole were at the front: a
        position-independent Step 3), ``"dpp-real"`` (this project's real-block variant: a
        complex pair is one 2x2 block with one index; not the paper's),
        ``"balanced"`` (balanced truncation, SLICOT AB09AD), ``"spa"`` (singular perturbation
        approximation, AB09ND), ``"schur"`` (Safonov-Chiang Schur method), ``"hankel"`` (Glover's
        optimal Hankel-norm approximation), ``"modal"`` (modal truncation by residue dominance).
    **options
        ``band`` (all methods): relative band around the imaginary axis counted as unstable
        (default :data:`~sbtwb_sim.reduction.decomposition.DEFAULT_BAND`); ``job`` (``"B"``
        square-root, default, or ``"N"`` balancing-free) and ``equil`` (``"N"`` default, ``"S"``
        to scale first) for ``balanced`` and ``spa``.

    Returns
    -------
    ReductionResult

    Raises
    ------
    ReductionError
        Unknown method or option, impossible order, order splitting a complex pair (dpp*, modal),
        non-finite entries, improper or discrete-time system.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ReductionError(
            f"unknown method (known: {', '.join(METHODS)})", key="method", value=method
        )
    func, allowed = _DISPATCH[method]
    band = options.pop("band", DEFAULT_BAND)
    for key in options:
        if key not in allowed:
            known = ", ".join(("band", *allowed))
            raise ReductionError(
                f"unknown option for method {method!r} (known: {known})",
                key=key,
                value=options[key],
            )
    dec = decompose(sys, band=band)
    n = dec.n_stable + dec.n_unstable
    order = check_order(order, n, dec.n_unstable)
    r = order - dec.n_unstable
    red = func(dec.stable, r, n_unstable=dec.n_unstable, **options)
    Au, Bu, Cu = (np.asarray(getattr(dec.unstable, k), dtype=float) for k in "ABC")
    nr, nu = red.A.shape[0], Au.shape[0]
    if nr != r:  # pragma: no cover - every method guarantees its order or raises
        raise ReductionError(
            f"method {method!r} returned order {nr + nu}", key="order", value=order
        )
    A = np.zeros((nr + nu, nr + nu))
    A[:nr, :nr] = red.A
    A[nr:, nr:] = Au
    B = np.vstack([red.B, Bu])
    C = np.hstack([red.C, Cu])
    D = dec.D + red.D
    system = control.ss(A, B, C, D)
    return ReductionResult(
        system=system,
        method=method,
        order=order,
        n_unstable=dec.n_unstable,
        unstable_poles=dec.unstable_poles,
        stable_order_kept=r,
        indices=np.asarray(red.indices, dtype=float),
        index_name=red.index_name,
        index_poles=red.index_poles,
        decomposition=dec,
        diagnostics=dict(red.diagnostics),
    )


def reduce(sys: Any, order: int, method: str = "dpp", **options: Any) -> control.StateSpace:
    """Reduce a system to ``order`` states (unstable part included); see :func:`reduce_detailed`."""
    return reduce_detailed(sys, order, method, **options).system
