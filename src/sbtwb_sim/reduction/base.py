"""The reductor base class: one subclass per method, each caching its decomposition.

``Reductor(sys, method)`` is a factory: it returns an instance of the method's class (looked up
in the registry that every subclass joins by naming its method). The base class does what all
methods share: the option check, Step 1 (the stable/unstable split, :func:`decompose`), the order
check, and adding the unstable part back to the reduced stable part. A subclass computes its
decomposition of the stable part once, lazily (:meth:`Reductor._prepare`), and reduces it to any
order from that cache (:meth:`Reductor._truncate`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import control
import numpy as np

from ..errors import ReductionError
from .checks import check_order
from .decomposition import DEFAULT_BAND, Decomposition, decompose
from .result import ReductionResult, StableReduction

__all__ = ["METHODS", "HankelSingularValueReductor", "Reductor"]

METHODS = ("dpp", "dpp-front", "dpp-real", "balanced", "spa", "schur", "hankel", "modal")
"""The methods' names, in the order reports list them."""

_REGISTRY: dict[str, type[Reductor]] = {}
_UNSET = object()


class Reductor:
    """Reduce one system with one method to any order; the shared work is done once.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous time, SISO or MIMO.
    method : str, optional
        One of :data:`METHODS` (see :func:`sbtwb_sim.reduction.reduce_detailed`); default
        ``"dpp"``. ``Reductor(sys, method)`` returns an instance of the method's class; a
        method class called directly takes no method (or its own).
    **options
        ``band`` (all methods) and the method's options (``job``, ``equil`` for ``balanced``
        and ``spa``; ``start`` for ``dpp`` and ``dpp-front``: a permutation of the stable poles'
        positions as ``zgees`` returns them, applied by ``ztrexc`` moves before Step 3, to
        measure how Step 3 depends on the starting order; ``coordinates`` for ``dpp`` and
        ``dpp-front``, for diagnostics: ``"hessenberg"`` (default) or ``"given"``, where Step
        2.1's complex Schur form is computed, see :func:`sbtwb_sim.reduction.dpp.starting_form`).

    Attributes
    ----------
    method : str
        The method's name.
    options : dict
        The method's options as given (``band`` excluded).
    decomposition : Decomposition
        Step 1: the stable/unstable split.

    Raises
    ------
    ReductionError
        Unknown method or option, bad system (see :func:`~sbtwb_sim.reduction.decompose`).
    """

    method: ClassVar[str] = ""
    option_names: ClassVar[tuple[str, ...]] = ()
    """The method's options besides ``band``."""
    index_name: ClassVar[str] = ""
    """What :attr:`indices` are."""
    pole_based: ClassVar[bool] = False
    """Whether the method ranks poles (its results carry ``index_poles``)."""

    def __init_subclass__(cls, method: str | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if method is not None:
            if method not in METHODS:  # pragma: no cover - a programming error
                raise ValueError(f"method {method!r} is not in METHODS")
            cls.method = method
            _REGISTRY[method] = cls

    def __new__(cls, sys: Any = None, method: Any = None, **options: Any) -> Reductor:
        if cls is Reductor:
            name = "dpp" if method is None else method
            if not isinstance(name, str) or name not in _REGISTRY:
                raise ReductionError(
                    f"unknown method (known: {', '.join(METHODS)})", key="method", value=name
                )
            cls = _REGISTRY[name]
        return super().__new__(cls)

    def __init__(self, sys: Any, method: Any = None, **options: Any) -> None:
        if method is not None and method != self.method:
            raise ReductionError(
                f"this reductor's method is {self.method!r}", key="method", value=method
            )
        band = options.pop("band", DEFAULT_BAND)
        for key in options:
            if key not in self.option_names:
                known = ", ".join(("band", *self.option_names))
                raise ReductionError(
                    f"unknown option for method {self.method!r} (known: {known})",
                    key=key,
                    value=options[key],
                )
        self.options = options
        self.decomposition: Decomposition = decompose(sys, band=band)
        self._cache: Any = _UNSET

    @property
    def n(self) -> int:
        """Order of the whole system."""
        return self.decomposition.n_stable + self.decomposition.n_unstable

    @property
    def n_unstable(self) -> int:
        """Number of unstable (and marginal) poles, kept exactly."""
        return self.decomposition.n_unstable

    def _cached(self) -> Any:
        """The method's decomposition of the stable part, computed on first use (None if empty)."""
        if self._cache is _UNSET:
            self._check_options()
            self._cache = self._prepare() if self.decomposition.n_stable else None
        return self._cache

    def _check_options(self) -> None:
        """Check the method's option values (the names are checked on construction)."""

    def _prepare(self) -> Any:  # pragma: no cover - every method overrides it
        """The method's decomposition of the (non-empty) stable part."""
        raise NotImplementedError

    def _truncate(self, r: int) -> StableReduction:  # pragma: no cover - every method overrides
        """The stable part reduced to ``r`` states, from :meth:`_cached`."""
        raise NotImplementedError

    def _indices(self) -> np.ndarray:  # pragma: no cover - every method overrides it
        raise NotImplementedError

    def _stable(self, r: int) -> StableReduction:
        cache = self._cached()
        if cache is None:
            return StableReduction.empty(
                self.decomposition.stable, self.index_name, pole_based=self.pole_based
            )
        return self._truncate(r)

    @property
    def ordering(self) -> Any:
        """DPP's Steps 2-3 result (:class:`~sbtwb_sim.reduction.dpp.DppOrdering` for ``dpp`` and
        ``dpp-front``, the reordered realisation for ``dpp-real``); None for other methods."""
        return None

    @property
    def indices(self) -> np.ndarray:
        """The stable part's ranking: HSVs (largest first) or dominance indices (as selected)."""
        if self._cached() is None:
            return np.zeros(0)
        return self._indices()

    def error_bounds(self) -> np.ndarray:
        """A-priori bound on ``||G - G_r||_inf`` for every total order ``r = 0 .. n``.

        NaN where the method has no bound, and below the number of unstable poles (no valid
        reduction there).
        """
        return np.full(self.n + 1, np.nan)

    def error_bound(self, r: int) -> float | None:
        """``error_bounds()[r]`` after checking ``r``; None where the method has no bound."""
        order = check_order(r, self.n, self.n_unstable)
        value = float(self.error_bounds()[order])
        return None if np.isnan(value) else value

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
            indices=np.array(red.indices, dtype=float),
            index_name=red.index_name,
            index_poles=None if red.index_poles is None else np.array(red.index_poles),
            decomposition=dec,
            diagnostics=dict(red.diagnostics),
        )

    def reduce(self, order: int) -> control.StateSpace:
        """The reduced system of ``order`` states (unstable part included)."""
        return self.reduce_detailed(order).system


class HankelSingularValueReductor(Reductor):
    """A method ranked by the Hankel singular values, with the a-priori bound
    ``||G - G_r||_inf <= 2 sum of the discarded HSVs`` of the stable part (balanced truncation,
    SPA, the Schur method; for the Hankel-norm approximation with ``D`` kept)."""

    index_name: ClassVar[str] = "hankel singular values"

    def _hsv(self) -> np.ndarray:  # pragma: no cover - every method overrides it
        """The Hankel singular values of the (non-empty) stable part, largest first."""
        raise NotImplementedError

    def _indices(self) -> np.ndarray:
        return self._hsv()

    def error_bounds(self) -> np.ndarray:
        """``2 sum(sigma_{k+1} ..)`` at total order ``n_u + k``; NaN below ``n_u``."""
        bounds = np.full(self.n + 1, np.nan)
        hsv = self.indices
        for k in range(self.decomposition.n_stable + 1):
            bounds[self.n_unstable + k] = float(2.0 * np.sum(hsv[k:]))
        return bounds
