"""Helpers for real Schur (quasi-triangular) forms: block structure, standardisation, poles."""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["block_pole", "block_sizes", "ensure_schur", "standardise_blocks"]


def block_sizes(T: np.ndarray, start: int = 0, stop: int | None = None) -> list[int]:
    """Sizes (1 or 2) of the diagonal blocks of quasi-triangular ``T`` in rows ``start:stop``.

    ``start`` must be the first row of a block.
    """
    n = T.shape[0] if stop is None else stop
    sizes: list[int] = []
    i = start
    while i < n:
        if i + 1 < T.shape[0] and T[i + 1, i] != 0.0:
            sizes.append(2)
            i += 2
        else:
            sizes.append(1)
            i += 1
    return sizes


def _is_quasi_triangular(T: np.ndarray) -> bool:
    n = T.shape[0]
    if n < 2:
        return True
    if np.any(np.tril(T, -2)):
        return False
    sub = np.diag(T, -1) != 0.0
    return not np.any(sub[1:] & sub[:-1])


def ensure_schur(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A = U T U^T`` with ``T`` in real Schur form; ``U = I`` when ``A`` already is one."""
    if _is_quasi_triangular(A):
        return np.array(A, dtype=float, order="F"), np.eye(A.shape[0])
    T, U = scipy.linalg.schur(A, output="real")
    return np.asfortranarray(T), U


def standardise_blocks(T: np.ndarray, B: np.ndarray, C: np.ndarray) -> None:
    """Rotate every 2x2 diagonal block of ``T`` to LAPACK's standard form, in place.

    A standard block has equal diagonal entries (and off-diagonal entries of opposite sign), as
    ``dtrexc`` expects. Each rotation is orthogonal, applied to rows and columns of ``T``, rows of
    ``B`` and columns of ``C``; it costs O(n) per block.
    """
    i = 0
    n = T.shape[0]
    while i < n - 1:
        if T[i + 1, i] == 0.0:
            i += 1
            continue
        a, b, c, d = T[i, i], T[i, i + 1], T[i + 1, i], T[i + 1, i + 1]
        # G = [[cs, -sn], [sn, cs]]; (G^T M G) has equal diagonal when tan(2t) = (d - a) / (b + c)
        theta = 0.5 * np.arctan2(d - a, b + c)
        cs, sn = np.cos(theta), np.sin(theta)
        G = np.array([[cs, -sn], [sn, cs]])
        s = slice(i, i + 2)
        T[:, s] = T[:, s] @ G
        T[s, :] = G.T @ T[s, :]
        B[s, :] = G.T @ B[s, :]
        C[:, s] = C[:, s] @ G
        mean = 0.5 * (T[i, i] + T[i + 1, i + 1])
        T[i, i] = T[i + 1, i + 1] = mean
        i += 2


def block_pole(T: np.ndarray, i: int, size: int) -> complex:
    """The eigenvalue of the diagonal block at row ``i`` (for a 2x2 block, the one with Im > 0)."""
    if size == 1:
        return complex(T[i, i])
    lam = np.linalg.eigvals(T[i : i + 2, i : i + 2])
    return complex(lam[np.argmax(lam.imag)])
