"""``reduce`` and ``reduce_detailed``: decompose, reduce the stable part, add the rest back.

Both are the one-call form of :class:`~sbtwb_sim.reduction.reductor.Reductor` (which caches
the method's decomposition for further orders).
"""

from __future__ import annotations

from typing import Any

import control

from .reductor import METHODS, Reductor
from .result import ReductionResult

__all__ = ["METHODS", "reduce", "reduce_detailed"]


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
        ``band`` (all methods): relative simple band around the imaginary axis counted as
        unstable (default :data:`~sbtwb_sim.reduction.decomposition.DEFAULT_BAND`, see
        :mod:`sbtwb_sim.poles`); ``job`` (``"B"`` square-root, default, or ``"N"``
        balancing-free) and ``equil`` (``"N"`` default, ``"S"`` to scale first) for
        ``balanced`` and ``spa``; ``start`` (``dpp``, ``dpp-front``): a starting order for
        Step 3, and ``coordinates`` (``dpp``, ``dpp-front``, diagnostics): where Step 2.1's
        Schur form is computed (see :class:`~sbtwb_sim.reduction.Reductor`).

    Returns
    -------
    ReductionResult

    Raises
    ------
    ReductionError
        Unknown method or option, impossible order, order splitting a complex pair (dpp*, modal),
        non-finite entries, improper or discrete-time system.
    """
    return Reductor(sys, method, **options).reduce_detailed(order)


def reduce(sys: Any, order: int, method: str = "dpp", **options: Any) -> control.StateSpace:
    """Reduce a system to ``order`` states (unstable part included); see :func:`reduce_detailed`."""
    return reduce_detailed(sys, order, method, **options).system
