"""Frequency responses of state-space systems on a grid, without polynomials.

``G(j w) = C (j w I - A)^-1 B + D`` is evaluated after one orthogonal reduction of ``A`` to upper
Hessenberg form (``scipy.linalg.hessenberg``); each frequency is then a dense complex solve of a
small system, done in batches.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg

__all__ = ["siso_response"]

_BATCH = 2048


def siso_response(sys: control.StateSpace, omega: np.ndarray) -> np.ndarray:
    """The complex frequency response of a SISO system at the angular frequencies ``omega``.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time SISO system.
    omega : array_like
        Angular frequencies [rad/s].

    Returns
    -------
    ndarray of complex, shape like ``omega``
    """
    w = np.asarray(omega, dtype=float)
    A = np.asarray(sys.A, dtype=float)
    B = np.asarray(sys.B, dtype=float)[:, 0]
    C = np.asarray(sys.C, dtype=float)[0]
    d = complex(np.asarray(sys.D, dtype=float)[0, 0])
    n = A.shape[0]
    flat = w.ravel()
    if n == 0:
        return np.full(w.shape, d, dtype=complex)
    H, Q = scipy.linalg.hessenberg(A, calc_q=True)
    b = Q.T @ B
    c = C @ Q
    out = np.empty(flat.size, dtype=complex)
    eye = np.eye(n)
    for start in range(0, flat.size, _BATCH):
        ws = flat[start : start + _BATCH]
        M = 1j * ws[:, None, None] * eye[None] - H[None]
        rhs = np.broadcast_to(b.astype(complex), (ws.size, n))[..., None]
        with np.errstate(all="ignore"):
            x = np.linalg.solve(M, rhs)[..., 0]
        out[start : start + ws.size] = x @ c + d
    return out.reshape(w.shape)
