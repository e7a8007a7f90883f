"""The Schur method of Safonov and Chiang (MATLAB ``schurmr``), on the stable part.

M. G. Safonov, R. Y. Chiang, "A Schur method for balanced-truncation model reduction", IEEE TAC
34(7), 1989. With the Gramians ``P`` and ``Q``, the eigenvalues of ``P Q`` are the squared Hankel
singular values. Two ordered real Schur decompositions of ``P Q`` give orthonormal bases: ``V_R``
of the right invariant subspace of the ``r`` largest eigenvalues, ``V_L`` of the orthogonal
complement of the invariant subspace of the ``n - r`` smallest. With ``E = V_L^T V_R = U_E S_E
V_E^T`` (SVD), ``S_L = V_L U_E S_E^-1/2`` and ``S_R = V_R V_E S_E^-1/2`` give the reduced model
``(S_L^T A S_R, S_L^T B, C S_R)``. No balancing transformation is formed.

In exact arithmetic the transfer function equals balanced truncation's; SLICOT AB09AD with
``job = 'N'`` (Varga's balancing-free square-root method: SVD of the product of the Gramians'
Cholesky factors, then orthonormal bases by QR) is a different algorithm reaching the same
transfer function, so this module implements Safonov-Chiang explicitly. The Gramians are formed
from their Cholesky factors (SB03OD), and the Hankel singular values reported are the singular
values of ``R S`` (``Q = R^T R``, ``P = S S^T``), more accurate than ``sqrt(eig(P Q))``.

What is cached: the Schur form and Gramian factors of the stable part, the Hankel singular
values and the unsorted real Schur form of ``P Q`` (LAPACK ``dgees``). The two ordered Schur
forms of each order are that form reordered by LAPACK ``dtrsen``, which is what ``dgees`` does
when asked to sort, so they are the ones a fresh ordered ``dgees`` returns (:func:`ordered_basis`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dtrsen, get_lapack_funcs

from ..errors import ReductionError
from .base import HankelSingularValueReductor
from .gramians import controllability_factor, observability_factor
from .result import StableReduction
from .triangular import ensure_schur

__all__ = ["INDEX_NAME", "SchurReductor", "ordered_basis", "unsorted_schur"]

INDEX_NAME = "hankel singular values"

_SMALL = float(np.sqrt(np.finfo(float).tiny) / np.finfo(float).eps)
"""``dgees`` scales a matrix whose largest entry lies outside ``[_SMALL, 1 / _SMALL]``."""


def unsorted_schur(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The real Schur form ``(T, Z, wr, wi)`` of ``M`` as :func:`scipy.linalg.schur` computes it.

    ``dgees`` with the workspace :func:`scipy.linalg.schur` queries, before any sorting; None
    where ``dgees`` would scale ``M`` first (then sorting is not a reordering of this form).

    Raises
    ------
    ValueError
        ``M`` has non-finite entries.
    numpy.linalg.LinAlgError
        The QR algorithm did not converge.
    """
    a = np.asarray_chkfinite(M)
    big = float(np.max(np.abs(a))) if a.size else 0.0
    if big and not _SMALL <= big <= 1.0 / _SMALL:
        return None
    (gees,) = get_lapack_funcs(("gees",), (a,))
    lwork = gees(lambda x, y=None: None, a, lwork=-1)[-2][0].real.astype(np.int_)
    T, _sdim, wr, wi, Z, _work, info = gees(lambda x, y=None: None, a, lwork=lwork, sort_t=0)
    if info > 0:
        raise np.linalg.LinAlgError("Schur form not found. Possibly ill-conditioned.")
    return T, Z, wr, wi


def _sorted_dimension(select: Callable[[float, float], bool], wr: np.ndarray, wi: np.ndarray):
    """``dgees``'s check after reordering: ``(sdim, ok)``, ``ok`` False if a selected
    eigenvalue follows an unselected one."""
    last, last2, ok = True, True, True
    sdim, ip = 0, 0
    for re, im in zip(wr.tolist(), wi.tolist(), strict=True):
        cur = bool(select(re, im))
        if im == 0.0:
            sdim += cur
            ip = 0
            ok &= not (cur and not last)
        elif ip == 1:  # the second eigenvalue of a pair
            cur = cur or last
            last = cur
            sdim += 2 * cur
            ip = -1
            ok &= not (cur and not last2)
        else:
            ip = 1
        last2, last = last, cur
    return sdim, ok


def ordered_basis(
    M: np.ndarray, schur: Any, select: Callable[[float, float], bool]
) -> tuple[np.ndarray, int]:
    """Schur vectors and ``sdim`` of ``scipy.linalg.schur(M, output="real", sort=select)``.

    ``schur`` is :func:`unsorted_schur`'s result for ``M``: the selected eigenvalues are moved to
    the front by ``dtrsen``, as ``dgees`` does.

    Raises
    ------
    numpy.linalg.LinAlgError
        As :func:`scipy.linalg.schur` does, when the reordering fails.
    """
    if schur is None:
        _, Z, sdim = scipy.linalg.schur(M, output="real", sort=select)
        return Z, int(sdim)
    T, Z, wr, wi = schur
    chosen = np.array([bool(select(a, b)) for a, b in zip(wr.tolist(), wi.tolist(), strict=True)])
    _, Zs, wr_s, wi_s, _m, _s, _sep, info = dtrsen(chosen.astype(np.int32), T, Z, job="N")
    sdim, ok = _sorted_dimension(select, wr_s, wi_s)
    if not ok:
        raise np.linalg.LinAlgError("Leading eigenvalues do not satisfy sort condition.")
    if info > 0:
        raise np.linalg.LinAlgError("Eigenvalues could not be separated for reordering.")
    return Zs, sdim


class SchurReductor(HankelSingularValueReductor, method="schur"):
    """The Safonov-Chiang Schur method on the stable part (module docstring)."""

    def _prepare(self) -> dict[str, Any]:
        A0, B0, C0 = (np.asarray(getattr(self.decomposition.stable, k), dtype=float) for k in "ABC")
        T, U = ensure_schur(A0)
        Bs, Cs = U.T @ B0, C0 @ U
        S = controllability_factor(T, Bs)
        R = observability_factor(T, Cs)
        hsv = scipy.linalg.svd(R @ S, compute_uv=False)
        return {"A": A0, "B": B0, "C": C0, "T": T, "Bs": Bs, "Cs": Cs, "S": S, "R": R, "hsv": hsv}

    def _hsv(self) -> np.ndarray:
        return self._cached()["hsv"]

    def _product(self, cache: dict[str, Any]) -> tuple[np.ndarray, Any]:
        """``P Q`` and its unsorted Schur form, computed on first use."""
        if "PQ" not in cache:
            S, R = cache["S"], cache["R"]
            cache["PQ"] = (S @ S.T) @ (R.T @ R)
            cache["PQ_schur"] = unsorted_schur(cache["PQ"])
        return cache["PQ"], cache["PQ_schur"]

    def _truncate(self, r: int) -> StableReduction:
        """The reduction to ``r`` states.

        Raises
        ------
        ReductionError
            ``sigma_r`` and ``sigma_{r+1}`` cannot be separated (equal to working precision).
        """
        cache = self._cached()
        hsv = cache["hsv"]
        n, m = cache["B"].shape
        p = cache["C"].shape[0]
        zero_d = np.zeros((p, m))
        if r == n:
            return StableReduction(
                cache["A"].copy(), cache["B"].copy(), cache["C"].copy(), zero_d, hsv, INDEX_NAME
            )
        if r == 0:
            return StableReduction(
                np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), zero_d, hsv, INDEX_NAME
            )
        PQ, schur = self._product(cache)
        if hsv[r] <= 0.0:
            thr = 0.5 * hsv[r - 1] ** 2
        else:
            thr = hsv[r - 1] * hsv[r]  # geometric mean of sigma_r^2 and sigma_{r+1}^2
        VR, kr = ordered_basis(PQ, schur, lambda re, im: re > thr)
        VL, kl = ordered_basis(PQ, schur, lambda re, im: re <= thr)
        if kr != r or kl != n - r:
            raise ReductionError(
                f"the Schur method cannot split the Hankel singular values sigma_{r} = "
                f"{hsv[r - 1]:.6g} and sigma_{r + 1} = {hsv[r]:.6g} (eigenvalues of P Q too "
                "close); choose another order",
                key="order",
                value=r + self.n_unstable,
            )
        VR = VR[:, :r]
        VL = VL[:, n - r :]
        UE, sE, VEt = scipy.linalg.svd(VL.T @ VR)
        scale = 1.0 / np.sqrt(sE)
        SL = (VL @ UE) * scale
        SR = (VR @ VEt.T) * scale
        Ar = SL.T @ cache["T"] @ SR
        Br = SL.T @ cache["Bs"]
        Cr = cache["Cs"] @ SR
        return StableReduction(Ar, Br, Cr, zero_d, hsv, INDEX_NAME)
