"""One cached reductor per system and method, in the way pyMOR's reductors work.

``Reductor(sys, method)`` does the stable/unstable split (Step 1), the Gramian factors and, for
the DPP methods, Steps 2 and 3 (the triangular realisation and the ordering) once;
``.reduce(r)`` for any order is then a truncation. ``.indices`` are the Hankel singular values
or the dominance indices of the stable part; ``.error_bound(r)`` the a-priori H-infinity bound
where the method has one. :func:`sbtwb_sim.reduction.reduce` is the one-call form, built on this
class, so both give identical results.

>>> from sbtwb_sim import controllers
>>> from sbtwb_sim.reduction import Reductor
>>> red = Reductor(controllers.load("paper_r15"), method="balanced")
>>> [red.reduce(r).nstates for r in (4, 5, 6)]
[4, 5, 6]
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import control
import numpy as np
import scipy.linalg

from ..errors import ReductionError
from . import balanced, dpp, dpp_real, hankel, modal, schur
from .checks import check_order
from .decomposition import DEFAULT_BAND, Decomposition, decompose
from .gramians import controllability_factor, observability_factor
from .result import ReductionResult, StableReduction
from .triangular import ensure_schur

__all__ = ["BOUND_METHODS", "METHODS", "Reductor"]

METHODS = ("dpp", "dpp-front", "dpp-real", "balanced", "spa", "schur", "hankel", "modal")

BOUND_METHODS = ("balanced", "spa", "schur", "hankel")
"""Methods with the a-priori bound ``||G - G_r||_inf <= 2 sum of the discarded HSVs``."""

# method -> (function(stable, r, n_unstable=..., **options) -> StableReduction, allowed options)
_DISPATCH: dict[str, tuple[Callable[..., StableReduction], tuple[str, ...]]] = {
    "dpp": (dpp.reduce_stable, ("start", "coordinates")),
    "dpp-front": (dpp.reduce_front, ("start", "coordinates")),
    "dpp-real": (dpp_real.reduce_stable, ()),
    "balanced": (balanced.reduce_balanced, ("job", "equil")),
    "spa": (balanced.reduce_spa, ("job", "equil")),
    "schur": (schur.reduce_stable, ()),
    "hankel": (hankel.reduce_stable, ()),
    "modal": (modal.reduce_stable, ()),
}


def _hsv(stable: control.StateSpace) -> np.ndarray:
    """Hankel singular values of a stable part: singular values of ``R S`` (SB03OD factors)."""
    if stable.nstates == 0:
        return np.zeros(0)
    A, B, C = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
    T, U = ensure_schur(A)
    S = controllability_factor(T, U.T @ B)
    R = observability_factor(T, C @ U)
    return scipy.linalg.svd(R @ S, compute_uv=False)


class Reductor:
    """Reduce one system with one method to any order; the shared work is done once.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous time, SISO or MIMO.
    method : str
        One of :data:`METHODS` (see :func:`sbtwb_sim.reduction.reduce_detailed`).
    **options
        ``band`` (all methods) and the method's options (``job``, ``equil`` for ``balanced``
        and ``spa``; ``start`` for ``dpp`` and ``dpp-front``: a permutation of the stable poles'
        positions as ``zgees`` returns them, applied by ``ztrexc`` moves before Step 3, to
        measure how Step 3 depends on the starting order; ``coordinates`` for ``dpp`` and
        ``dpp-front``, for diagnostics: ``"hessenberg"`` (default) or ``"given"``, where Step
        2.1's complex Schur form is computed, see :func:`sbtwb_sim.reduction.dpp.starting_form`).

    Attributes
    ----------
    decomposition : Decomposition
        Step 1: the stable/unstable split.

    Raises
    ------
    ReductionError
        Unknown method or option, bad system (see :func:`~sbtwb_sim.reduction.decompose`).
    """

    def __init__(self, sys: Any, method: str = "dpp", **options: Any) -> None:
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
        self.method = method
        self.options = options
        self._func = func
        self.decomposition: Decomposition = decompose(sys, band=band)
        self._prepared: Any = None
        self._hsv: np.ndarray | None = None
        self._modal: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def n(self) -> int:
        """Order of the whole system."""
        return self.decomposition.n_stable + self.decomposition.n_unstable

    def _prepare(self) -> Any:
        if self._prepared is None and self.decomposition.n_stable:
            stable = self.decomposition.stable
            if self.method in ("dpp", "dpp-front"):
                variant = "current" if self.method == "dpp" else "front"
                self._prepared = dpp.prepare(
                    stable,
                    variant,
                    start=self.options.get("start"),
                    coordinates=self.options.get("coordinates", "hessenberg"),
                )
            elif self.method == "dpp-real":
                self._prepared = dpp_real.prepare(stable)
        return self._prepared

    @property
    def ordering(self) -> Any:
        """DPP's Steps 2-3 result (:class:`~sbtwb_sim.reduction.dpp.DppOrdering` for ``dpp`` and
        ``dpp-front``, the reordered realisation for ``dpp-real``); None for other methods."""
        return self._prepare()

    def _stable(self, r: int) -> StableReduction:
        nu = self.decomposition.n_unstable
        stable = self.decomposition.stable
        if self.method in ("dpp", "dpp-front", "dpp-real"):
            if stable.nstates == 0:
                return StableReduction.empty(stable, dpp_real.INDEX_NAME, pole_based=True)
            prepared = self._prepare()
            if self.method == "dpp-real":
                return dpp_real.truncate(prepared, r, n_unstable=nu)
            return dpp.truncate(prepared, r, n_unstable=nu)
        return self._func(stable, r, n_unstable=nu, **self.options)

    @property
    def indices(self) -> np.ndarray:
        """The stable part's ranking: HSVs (largest first) or dominance indices (as selected)."""
        if self.method in ("dpp", "dpp-front"):
            prep = self._prepare()
            return np.zeros(0) if prep is None else np.asarray(prep.indices, dtype=float)
        if self.method == "dpp-real":
            prep = self._prepare()
            return np.zeros(0) if prep is None else np.asarray(prep[4], dtype=float)
        if self.method == "modal":
            if self._modal is None:
                stable = self.decomposition.stable
                if stable.nstates == 0:
                    self._modal = (np.zeros(0), np.zeros(0, dtype=complex))
                else:
                    A, B, C = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
                    T, U = ensure_schur(A)
                    _sizes, poles, idx = modal.residue_indices(T, U.T @ B, C @ U)
                    order = np.argsort(-idx, kind="stable")
                    self._modal = (idx[order], poles[order])
            return self._modal[0]
        if self._hsv is None:
            self._hsv = _hsv(self.decomposition.stable)
        return self._hsv

    def error_bound(self, r: int) -> float | None:
        """A-priori bound on ``||G - G_r||_inf`` at total order ``r`` (None if the method has none).

        Twice the sum of the discarded Hankel singular values of the stable part (balanced
        truncation, SPA, the Schur method; for the Hankel-norm approximation with ``D`` kept).
        """
        if self.method not in BOUND_METHODS:
            return None
        order = check_order(r, self.n, self.decomposition.n_unstable)
        k = order - self.decomposition.n_unstable
        return float(2.0 * np.sum(self.indices[k:]))

    def reduce_detailed(self, order: int) -> ReductionResult:
        """Reduce to ``order`` states (unstable part included) and say how."""
        dec = self.decomposition
        order = check_order(order, self.n, dec.n_unstable)
        r = order - dec.n_unstable
        red = self._stable(r)
        Au, Bu, Cu = (np.asarray(getattr(dec.unstable, k), dtype=float) for k in "ABC")
        nr, nu = red.A.shape[0], Au.shape[0]
        if nr != r:  # pragma: no cover - every method guarantees its order or raises
            raise ReductionError(
                f"method {self.method!r} returned order {nr + nu}", key="order", value=order
            )
        A = np.zeros((nr + nu, nr + nu))
        A[:nr, :nr] = red.A
        A[nr:, nr:] = Au
        B = np.vstack([red.B, Bu])
        C = np.hstack([red.C, Cu])
        D = dec.D + red.D
        return ReductionResult(
            system=control.ss(A, B, C, D),
            method=self.method,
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

    def reduce(self, order: int) -> control.StateSpace:
        """The reduced system of ``order`` states (unstable part included)."""
        return self.reduce_detailed(order).system
