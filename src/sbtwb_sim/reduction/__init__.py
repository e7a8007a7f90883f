"""Model-order reduction of stable and unstable LTI systems: DPP (the paper's) and its peers.

Every method works on the same additive decomposition ``G = G_stable + G_unstable + D``
(:func:`decompose`): the unstable part (with the poles on or near the imaginary axis) is kept
exactly and only the stable part is reduced. ``order`` always counts the whole reduced system.

>>> from sbtwb_sim import controllers
>>> from sbtwb_sim.reduction import reduce_detailed
>>> res = reduce_detailed(controllers.load("paper_r15"), 4, method="dpp")
>>> res.system.nstates, res.n_unstable
(4, 3)
"""

from __future__ import annotations

from .api import METHODS, reduce, reduce_detailed
from .decomposition import DEFAULT_BAND, Decomposition, decompose
from .reductor import (
    BalancedReductor,
    DPPFrontReductor,
    DPPRealReductor,
    DPPReductor,
    HankelReductor,
    ModalReductor,
    Reductor,
    SchurReductor,
    SPAReductor,
)
from .result import ReductionResult

__all__ = [
    "DEFAULT_BAND",
    "METHODS",
    "BalancedReductor",
    "DPPFrontReductor",
    "DPPRealReductor",
    "DPPReductor",
    "Decomposition",
    "HankelReductor",
    "ModalReductor",
    "ReductionResult",
    "Reductor",
    "SPAReductor",
    "SchurReductor",
    "decompose",
    "reduce",
    "reduce_detailed",
]
