"""Frequency responses of state-space systems on a grid, without polynomials.

``G(j w) = C (j w I - A)^-1 B + D`` is evaluated after one orthogonal reduction of ``A`` to upper
Hessenberg form ``H = Q^T A Q`` (``scipy.linalg.hessenberg``, LAPACK). Each frequency is then the
solve ``(j w I - H) x = Q^T B`` by Gaussian elimination with partial pivoting, which on a
Hessenberg matrix chooses between two rows per column (what LAPACK's dense solve does on it),
followed by back substitution; both are vectorised over the frequencies, so a grid of ``W``
points costs ``O(W n^2)`` in ``O(n)`` array operations instead of ``W`` dense ``O(n^3)`` solves.
(A complex Schur form would make the solve triangular, but it moves the eigenvalues of
near-defective blocks, such as the controllers' double pole at the origin, by ``sqrt(eps)``.)

:class:`FrequencyResponse` also returns a round-off scale of each value, ``||c|| ||x|| + |d|``
(``c = C Z``): the computed value is only known to within a small multiple of ``eps`` times this
scale, so a value below it is round-off (used by :mod:`.margins` to tell sign changes of
``Im L`` at round-off from real crossings).
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg

__all__ = ["FrequencyResponse", "siso_response"]

_BATCH = 4096


class FrequencyResponse:
    """The frequency response of one continuous-time SISO system, its Hessenberg form computed once.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time SISO system.
    """

    def __init__(self, sys: control.StateSpace) -> None:
        A = np.asarray(sys.A, dtype=float)
        B = np.asarray(sys.B, dtype=float)[:, 0]
        C = np.asarray(sys.C, dtype=float)[0]
        self.order = int(A.shape[0])
        self._d = complex(np.asarray(sys.D, dtype=float)[0, 0])
        if self.order:
            H, Q = scipy.linalg.hessenberg(A, calc_q=True)
            self._H = H
            self._b = Q.T @ B
            self._c = C @ Q
            self._cnorm = float(np.linalg.norm(self._c))

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        """``G(j w)`` at the angular frequencies ``omega`` [rad/s], shaped like ``omega``."""
        return self.evaluate(omega)[0]

    def evaluate(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``G(j w)`` and its round-off scale ``||c|| ||x|| + |d|``, both shaped like ``omega``."""
        w = np.asarray(omega, dtype=float)
        flat = w.ravel()
        if self.order == 0:
            return np.full(w.shape, self._d, dtype=complex), np.full(w.shape, abs(self._d))
        val = np.empty(flat.size, dtype=complex)
        scale = np.empty(flat.size)
        for start in range(0, flat.size, _BATCH):
            stop = start + _BATCH
            x = self._solve(1j * flat[start:stop])
            with np.errstate(all="ignore"):
                val[start:stop] = x @ self._c + self._d
                scale[start:stop] = self._cnorm * np.linalg.norm(x, axis=1) + abs(self._d)
        return val.reshape(w.shape), scale.reshape(w.shape)

    def _solve(self, jw: np.ndarray) -> np.ndarray:
        """``x`` with ``(j w I - H) x = b`` for each ``j w`` (rows), by pivoted elimination.

        The arrays are laid out frequency-last, ``(column, frequency)``; step ``k`` only
        touches columns ``k..n-1`` (row ``k + 1`` of ``H`` is zero left of column ``k``).
        """
        n, H, b = self.order, self._H, self._b
        m = jw.size
        # the current row of the reduced matrix (columns k..n-1) and its right-hand side
        cur = np.repeat(-H[0][:, None].astype(complex), m, axis=1)
        cur[0] += jw
        cur_rhs = np.full(m, b[0], dtype=complex)
        upper: list[np.ndarray] = []  # row k of U, columns k..n-1
        rhs: list[np.ndarray] = []
        with np.errstate(all="ignore"):
            for k in range(n - 1):
                nxt = np.repeat(-H[k + 1, k:][:, None].astype(complex), m, axis=1)
                nxt[1] += jw
                swap = np.abs(nxt[0]) > np.abs(cur[0])
                nxt_rhs = np.full(m, b[k + 1], dtype=complex)
                if swap.any():
                    tmp = cur[:, swap].copy()
                    cur[:, swap] = nxt[:, swap]
                    nxt[:, swap] = tmp
                    tmp_rhs = cur_rhs[swap].copy()
                    cur_rhs[swap] = nxt_rhs[swap]
                    nxt_rhs[swap] = tmp_rhs
                f = nxt[0] / cur[0]
                upper.append(cur)
                rhs.append(cur_rhs)
                cur = nxt[1:] - f * cur[1:]
                cur_rhs = nxt_rhs - f * cur_rhs
            upper.append(cur)
            rhs.append(cur_rhs)
            x = np.empty((n, m), dtype=complex)
            for k in range(n - 1, -1, -1):
                u = upper[k]
                r = rhs[k] - np.einsum("ij,ij->j", u[1:], x[k + 1 :]) if k < n - 1 else rhs[k]
                x[k] = r / u[0]
        return x.T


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
    return FrequencyResponse(sys)(omega)
