"""What a reduction returns: the reduced system and what the method ranked it by."""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from .decomposition import Decomposition

__all__ = ["ReductionResult", "StableReduction"]


@dataclass
class StableReduction:
    """A method's reduction of the stable part (internal currency between the method modules).

    Attributes
    ----------
    A, B, C : ndarray
        The reduced stable part, strictly proper.
    D : ndarray
        Feedthrough *added* by the method (zero except for ``spa``, which matches the DC gain).
    indices : ndarray
        Hankel singular values or dominance indices, largest first (the method's ranking).
    index_name : str
        What ``indices`` are.
    index_poles : ndarray or None
        For pole-based methods, the pole behind each index (a complex pair once, Im > 0).
    diagnostics : dict
        Numerical checks of the method, by name (e.g. DPP's output-normal residuals).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    indices: np.ndarray
    index_name: str
    index_poles: np.ndarray | None = None
    diagnostics: dict[str, float] = field(default_factory=dict)

    @classmethod
    def empty(
        cls, stable: control.StateSpace, index_name: str, *, pole_based: bool = False
    ) -> StableReduction:
        """The reduction of a stable part to nothing (order 0, no indices).

        Parameters
        ----------
        stable : control.StateSpace
            The stable part (only its numbers of inputs and outputs are used).
        index_name : str
            The method's :attr:`index_name`.
        pole_based : bool
            Whether the method ranks poles (``index_poles`` is then an empty complex array,
            else None).
        """
        p, m = stable.noutputs, stable.ninputs
        return cls(
            np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), np.zeros((p, m)),
            np.zeros(0), index_name, np.zeros(0, dtype=complex) if pole_based else None,
        )  # fmt: skip


@dataclass
class ReductionResult:
    """The reduced system and everything a report needs about how it was obtained.

    Attributes
    ----------
    system : control.StateSpace
        The reduced system, unstable part included, continuous time.
    method : str
        The method (one of :data:`~sbtwb_sim.reduction.METHODS`).
    order : int
        The order of ``system`` (unstable part included, as in Table II).
    n_unstable : int
        Number of unstable (and marginal) poles, kept exactly.
    unstable_poles : ndarray
        Those poles [1/s].
    stable_order_kept : int
        ``order - n_unstable``: the order of the reduced stable part.
    indices : ndarray
        Hankel singular values or dominance indices of the stable part, in the order the method
        ranks them, largest first. For ``dpp`` each is the index a pole had when the greedy step
        selected it (the largest among the poles not yet placed; the sequence is usually, but
        not necessarily, decreasing, since moving a pole changes the others' indices).
    index_name : str
        ``"hankel singular values"``, ``"H-infinity dominance index"``, ``"residue dominance
        index"``.
    index_poles : ndarray or None
        For ``dpp`` and ``modal``: the pole behind each index (a complex pair shares one index and
        is listed once, with positive imaginary part).
    decomposition : Decomposition
        The stable/unstable split the reduction worked on.
    diagnostics : dict
        The method's numerical checks by name. DPP: ``step2_residual`` (output-normal residual of
        the whole triangular realisation) and ``kept_residual`` (of the returned part); see
        :func:`sbtwb_sim.reduction.dpp.output_normal_residual`.
    """

    system: control.StateSpace = field(repr=False)
    method: str
    order: int
    n_unstable: int
    unstable_poles: np.ndarray
    stable_order_kept: int
    indices: np.ndarray
    index_name: str
    index_poles: np.ndarray | None
    decomposition: Decomposition = field(repr=False)
    diagnostics: dict[str, float] = field(default_factory=dict)
