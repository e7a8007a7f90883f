"""Cholesky factors of a stable system's Gramians, computed directly (Hammarling, SB03OD)."""

from __future__ import annotations

import numpy as np
import slycot

from ..errors import ReductionError

__all__ = ["controllability_factor", "observability_factor", "unobservable_error"]


def observability_factor(T: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Upper-triangular ``R`` with ``T^T Q + Q T + C^T C = 0``, ``Q = R^T R``.

    ``T`` must be stable and in real Schur form (SB03OD with ``fact = 'F'``, ``trans = 'N'``).
    """
    n, q = T.shape[0], C.shape[0]
    if q > n:  # slycot fixes the array's shape to (n, n): use an n x n factor of C^T C instead
        C = np.linalg.qr(C, mode="r")
        q = n
    rhs = np.zeros((n, n))
    rhs[:q] = C
    R, scale, _ = slycot.sb03od(
        n, q, np.array(T, dtype=float), np.eye(n), rhs, "C", fact="F", trans="N"
    )
    return np.triu(R[:n, :n]) / scale


def controllability_factor(T: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Upper-triangular ``S`` with ``T P + P T^T + B B^T = 0``, ``P = S S^T``.

    ``T`` must be stable and in real Schur form (SB03OD with ``fact = 'F'``, ``trans = 'T'``).
    """
    n, m = T.shape[0], B.shape[1]
    if m > n:  # slycot fixes B's shape to (n, n) here: use an n x n factor of B B^T instead
        B = np.linalg.qr(B.T, mode="r").T
        m = n
    rhs = np.zeros((n, n))
    rhs[:, :m] = B
    S, scale, _ = slycot.sb03od(
        n, m, np.array(T, dtype=float), np.eye(n), rhs, "C", fact="F", trans="T"
    )
    return np.triu(S[:n, :n]) / scale


def unobservable_error() -> ReductionError:
    """DPP's error for a stable part whose observability Gramian's Cholesky factor is singular."""
    return ReductionError(
        "the stable part has an unobservable mode: the observability Gramian's Cholesky factor "
        "is singular, so DPP's triangular realisation T = U R^-1 does not exist; remove the "
        "unobservable modes first (e.g. control.minreal)",
        key="sys",
    )
