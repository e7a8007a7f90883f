"""Balanced truncation (SLICOT AB09AD) and singular perturbation approximation (AB09ND).

Both run on the stable part only, as MATLAB's ``balancmr``/``balred`` do for unstable systems.
``job="B"`` is the square-root method (a balanced reduced realisation), ``job="N"`` the
balancing-free square-root method (Varga): same transfer function, better-conditioned
realisation. Either exposes the Hankel singular values of the stable part.

What is cached. Square-root balanced truncation of order ``r`` is the leading ``r x r`` part of
the balanced minimal realisation (AB09AD projects with the leading ``r`` columns of the same
truncation matrices ``T = S V Sigma^-1/2`` and ``T^-1 = Sigma^-1/2 U^T R`` at every order), so
:class:`BalancedReductor` calls AB09AD once, at full order, and truncates. The balancing-free
bases (``job="N"``) are orthonormal bases of the leading ``r`` columns, which change with ``r``,
and SPA's residualisation ``A11 + A12 (-A22)^-1 A21`` at order ``r`` is ill-conditioned enough
that any other rounding path than SLICOT's own moves its result at the level of a unit roundoff
of the input amplified by the spread of the Hankel singular values; both therefore run SLICOT
per order (each order once) and cache the Hankel singular values.
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

import control
import numpy as np
import slycot
from slycot.exceptions import SlycotResultWarning

from ..errors import ReductionError
from .base import HankelSingularValueReductor
from .result import StableReduction

__all__ = ["INDEX_NAME", "BalancedReductor", "SPAReductor", "balanced_realisation"]

INDEX_NAME = "hankel singular values"


def _check_flags(job: Any, equil: Any) -> tuple[str, str]:
    if job not in ("B", "N"):
        raise ReductionError(
            "job must be 'B' (square root) or 'N' (balancing-free)", key="job", value=job
        )
    if equil not in ("N", "S"):
        raise ReductionError(
            "equil must be 'N' (no scaling) or 'S' (scale first)", key="equil", value=equil
        )
    return job, equil


def _check_order_reached(nr: int, r: int, hsv: np.ndarray, n_unstable: int) -> None:
    if nr < r:
        raise ReductionError(
            f"the stable part has only {nr} Hankel singular values above SLICOT's tolerance "
            f"(the rest, down to {float(hsv[-1]):.3g}, belong to numerically non-minimal modes); "
            f"the largest attainable order is {nr + n_unstable}",
            key="order",
            value=r + n_unstable,
        )


def _abc(stable: control.StateSpace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return tuple(np.asarray(getattr(stable, k), dtype=float) for k in "ABC")  # type: ignore[return-value]


def _ab09ad(
    stable: control.StateSpace, r: int, job: str, equil: str
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """SLICOT AB09AD on a stable part: ``(nr, Ar, Br, Cr, hsv)``, the arrays cut to ``nr``."""
    n, m, p = stable.nstates, stable.ninputs, stable.noutputs
    A, B, C = _abc(stable)
    nr, Ar, Br, Cr, hsv = slycot.ab09ad(
        "C", job, equil, n, m, p, A.copy(), B.copy(), C.copy(), nr=r, tol=0.0
    )
    nr = int(nr)
    return nr, np.array(Ar[:nr, :nr]), np.array(Br[:nr, :m]), np.array(Cr[:p, :nr]), hsv


def balanced_realisation(
    stable: control.StateSpace, job: str = "B", equil: str = "N"
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """AB09AD at full order: the minimal balanced realisation of a stable part.

    Returns
    -------
    nmin : int
        The numerically minimal order (Hankel singular values above SLICOT's tolerance).
    A, B, C : ndarray
        The balanced realisation of order ``nmin`` (``job="B"``).
    hsv : ndarray
        The Hankel singular values of the stable part, largest first (all ``n`` of them).
    """
    with warnings.catch_warnings():  # nr = n above the minimal order is the point here
        warnings.simplefilter("ignore", SlycotResultWarning)
        nmin, A, B, C, hsv = _ab09ad(stable, stable.nstates, job, equil)
    return nmin, A, B, C, np.asarray(hsv, dtype=float)


class _SlycotReductor(HankelSingularValueReductor):
    """Common part of the two SLICOT methods: the ``job`` and ``equil`` options."""

    option_names: ClassVar[tuple[str, ...]] = ("job", "equil")

    def _check_options(self) -> None:
        self.job, self.equil = _check_flags(
            self.options.get("job", "B"), self.options.get("equil", "N")
        )


class BalancedReductor(_SlycotReductor, method="balanced"):
    """Balanced truncation of the stable part (SLICOT AB09AD); see the module docstring.

    Options ``job`` (AB09AD's JOB: ``"B"`` square root, default, or ``"N"`` balancing-free) and
    ``equil`` (EQUIL: ``"N"``, default, or ``"S"`` to scale first).
    """

    def _prepare(self) -> dict[str, Any]:
        stable = self.decomposition.stable
        if self.job == "B":
            nmin, A, B, C, hsv = balanced_realisation(stable, self.job, self.equil)
            return {"nmin": nmin, "A": A, "B": B, "C": C, "hsv": hsv}
        return {"orders": {}, "hsv": None}

    def _hsv(self) -> np.ndarray:
        cache = self._cached()
        if cache["hsv"] is None:  # the HSVs precede AB09AD's choice of job; "B" at full order
            cache["hsv"] = balanced_realisation(self.decomposition.stable, "B", self.equil)[4]
        return cache["hsv"]

    def _truncate(self, r: int) -> StableReduction:
        cache = self._cached()
        p, m = self.decomposition.stable.noutputs, self.decomposition.stable.ninputs
        if self.job == "B":
            hsv = cache["hsv"]
            _check_order_reached(min(r, cache["nmin"]), r, hsv, self.n_unstable)
            # AB09AD returns before computing the Hankel singular values at order 0
            indices = hsv if r else np.zeros_like(hsv)
            return StableReduction(
                np.array(cache["A"][:r, :r]), np.array(cache["B"][:r]), np.array(cache["C"][:, :r]),
                np.zeros((p, m)), indices, INDEX_NAME,
            )  # fmt: skip
        if r not in cache["orders"]:
            nr, A, B, C, hsv = _ab09ad(self.decomposition.stable, r, self.job, self.equil)
            _check_order_reached(nr, r, hsv, self.n_unstable)
            cache["orders"][r] = (A, B, C, np.asarray(hsv, dtype=float))
        A, B, C, hsv = cache["orders"][r]
        return StableReduction(A.copy(), B.copy(), C.copy(), np.zeros((p, m)), hsv, INDEX_NAME)


class SPAReductor(_SlycotReductor, method="spa"):
    """Singular perturbation approximation of the stable part (SLICOT AB09ND).

    The DC gain of the stable part is kept, so the feedthrough changes: the reduced stable
    part's ``D`` is the feedthrough the method *adds*. Each order runs AB09ND once (module
    docstring); the Hankel singular values are computed once. Options as
    :class:`BalancedReductor`'s.
    """

    def _prepare(self) -> dict[str, Any]:
        return {"orders": {}, "hsv": None}

    def _ab09nd(
        self, r: int, job: str | None = None
    ) -> tuple[int, tuple[np.ndarray, ...], np.ndarray]:
        """AB09ND at order ``r`` with the reductor's options (``job`` overrides its JOB)."""
        stable = self.decomposition.stable
        n, m, p = stable.nstates, stable.ninputs, stable.noutputs
        A, B, C = _abc(stable)
        nr, Ar, Br, Cr, Dr, _ns, hsv = slycot.ab09nd(
            "C", job or self.job, self.equil, n, m, p, A.copy(), B.copy(), C.copy(),
            np.zeros((p, m)), alpha=0.0, nr=r, tol1=0.0, tol2=0.0,
        )  # fmt: skip
        nr = int(nr)
        parts = (np.array(Ar[:nr, :nr]), np.array(Br[:nr, :m]), np.array(Cr[:p, :nr]))
        return nr, (*parts, np.array(Dr[:p, :m])), np.asarray(hsv, dtype=float)

    def _hsv(self) -> np.ndarray:
        cache = self._cached()
        if cache["hsv"] is None:
            with warnings.catch_warnings():  # nr = n above the minimal order is the point here
                warnings.simplefilter("ignore", SlycotResultWarning)
                cache["hsv"] = self._ab09nd(self.decomposition.n_stable, "B")[2]
        return cache["hsv"]

    def _truncate(self, r: int) -> StableReduction:
        cache = self._cached()
        if r not in cache["orders"]:
            nr, matrices, hsv = self._ab09nd(r)
            _check_order_reached(nr, r, hsv, self.n_unstable)
            cache["orders"][r] = (*matrices, hsv)
            if cache["hsv"] is None:
                cache["hsv"] = hsv
        A, B, C, D, hsv = cache["orders"][r]
        return StableReduction(A.copy(), B.copy(), C.copy(), D.copy(), hsv, INDEX_NAME)
