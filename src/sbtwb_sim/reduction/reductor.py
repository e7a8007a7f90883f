"""One cached reductor per system and method, in the way pyMOR's reductors work.

``Reductor(sys, method)`` returns the method's reductor: :class:`~.dpp.DPPReductor`,
:class:`~.dpp.DPPFrontReductor`, :class:`~.dpp_real.DPPRealReductor`,
:class:`~.balanced.BalancedReductor`, :class:`~.balanced.SPAReductor`,
:class:`~.schur.SchurReductor`, :class:`~.hankel.HankelReductor` or
:class:`~.modal.ModalReductor`. Each does the stable/unstable split (Step 1) on construction
and its decomposition of the stable part (the Gramian factors and Hankel singular values, the
balanced realisation, DPP's Steps 2 and 3) once, on first use; ``.reduce(r)`` for any order is
then a truncation or a projection from that cache (what each caches: the method's module).
``.indices`` are the Hankel singular values or the dominance indices of the stable part;
``.error_bounds()`` the a-priori H-infinity bound at every order where the method has one.
:func:`sbtwb_sim.reduction.reduce` is the one-call form, built on this class, so both give
identical results.

>>> from sbtwb_sim import controllers
>>> from sbtwb_sim.reduction import Reductor
>>> red = Reductor(controllers.load("paper_r15"), method="balanced")
>>> type(red).__name__, [red.reduce(r).nstates for r in (4, 5, 6)]
('BalancedReductor', [4, 5, 6])
"""

from __future__ import annotations

from .balanced import BalancedReductor, SPAReductor
from .base import _REGISTRY, METHODS, HankelSingularValueReductor, Reductor
from .dpp import DPPFrontReductor, DPPReductor
from .dpp_real import DPPRealReductor
from .hankel import HankelReductor
from .modal import ModalReductor
from .schur import SchurReductor

__all__ = [
    "BOUND_METHODS",
    "METHODS",
    "BalancedReductor",
    "DPPFrontReductor",
    "DPPRealReductor",
    "DPPReductor",
    "HankelReductor",
    "ModalReductor",
    "Reductor",
    "SPAReductor",
    "SchurReductor",
]

BOUND_METHODS = tuple(m for m in METHODS if issubclass(_REGISTRY[m], HankelSingularValueReductor))
"""Methods with the a-priori bound ``||G - G_r||_inf <= 2 sum of the discarded HSVs``."""

if set(_REGISTRY) != set(METHODS):  # pragma: no cover - a programming error
    raise ImportError(f"reductors registered for {sorted(_REGISTRY)}, expected {METHODS}")
