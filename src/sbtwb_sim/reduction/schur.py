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
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg

from ..errors import ReductionError
from .gramians import controllability_factor, observability_factor
from .result import StableReduction
from .triangular import ensure_schur

__all__ = ["INDEX_NAME", "reduce_stable"]

INDEX_NAME = "hankel singular values"


def reduce_stable(stable: control.StateSpace, r: int, *, n_unstable: int = 0) -> StableReduction:
    """Safonov-Chiang Schur-method reduction of a stable part to ``r`` states.

    Raises
    ------
    ReductionError
        ``sigma_r`` and ``sigma_{r+1}`` cannot be separated (equal to working precision).
    """
    n, m, p = stable.nstates, stable.ninputs, stable.noutputs
    A0, B0, C0 = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
    if n == 0:
        return StableReduction(A0, B0, C0, np.zeros((p, m)), np.zeros(0), INDEX_NAME)
    T, U = ensure_schur(A0)
    Bs, Cs = U.T @ B0, C0 @ U
    S = controllability_factor(T, Bs)
    R = observability_factor(T, Cs)
    hsv = scipy.linalg.svd(R @ S, compute_uv=False)
    if r == n:
        return StableReduction(A0.copy(), B0.copy(), C0.copy(), np.zeros((p, m)), hsv, INDEX_NAME)
    if r == 0:
        return StableReduction(
            np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), np.zeros((p, m)), hsv, INDEX_NAME
        )
    PQ = (S @ S.T) @ (R.T @ R)
    if hsv[r] <= 0.0:
        thr = 0.5 * hsv[r - 1] ** 2
    else:
        thr = hsv[r - 1] * hsv[r]  # geometric mean of sigma_r^2 and sigma_{r+1}^2
    _, VR, kr = scipy.linalg.schur(PQ, output="real", sort=lambda re, im: re > thr)
    _, VL, kl = scipy.linalg.schur(PQ, output="real", sort=lambda re, im: re <= thr)
    if kr != r or kl != n - r:
        raise ReductionError(
            f"the Schur method cannot split the Hankel singular values sigma_{r} = "
            f"{hsv[r - 1]:.6g} and sigma_{r + 1} = {hsv[r]:.6g} (eigenvalues of P Q too close); "
            "choose another order",
            key="order",
            value=r + n_unstable,
        )
    VR = VR[:, :r]
    VL = VL[:, n - r :]
    UE, sE, VEt = scipy.linalg.svd(VL.T @ VR)
    scale = 1.0 / np.sqrt(sE)
    SL = (VL @ UE) * scale
    SR = (VR @ VEt.T) * scale
    Ar = SL.T @ T @ SR
    Br = SL.T @ Bs
    Cr = Cs @ SR
    return StableReduction(Ar, Br, Cr, np.zeros((p, m)), hsv, INDEX_NAME)
