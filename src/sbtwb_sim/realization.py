"""Numerically sound state-space realisations from zeros, poles and gain.

A 15th-order polynomial spans twenty orders of magnitude, so converting a transfer function
through a companion form loses the poles (eq. 7's double pole at the origin becomes +-3.6e-7). This
module realises a system as a *cascade of real first- and second-order sections*: the state matrix
is block lower triangular with one small companion block per section, so its eigenvalues are the
sections' own roots, computed from quadratics, and agree with the roots of the printed polynomials.
A final diagonal similarity (SLICOT TB01ID) balances the state scaling without touching the
block-triangular structure.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.signal
from slycot import tb01id

__all__ = ["polynomial_roots", "realize_tf", "realize_zpk"]


def polynomial_roots(coefficients: np.ndarray) -> np.ndarray:
    """Roots of a polynomial, exact zero roots kept exact.

    Parameters
    ----------
    coefficients : array_like
        Coefficients in descending powers of s. Leading zeros are ignored.

    Returns
    -------
    ndarray of complex
        The roots. Trailing zero coefficients give roots that are exactly 0; the remaining roots
        come from the eigenvalues of the (LAPACK-balanced) companion matrix, which are accurate
        relative to the coefficients even when they span many orders of magnitude.
    """
    c = np.trim_zeros(np.asarray(coefficients, dtype=float), "f")
    if c.size == 0:
        raise ValueError("the zero polynomial has no roots")
    n_exact = c.size - np.trim_zeros(c, "b").size
    core = np.trim_zeros(c, "b")
    roots = np.roots(core) if core.size > 1 else np.array([], dtype=complex)
    return np.concatenate([roots.astype(complex), np.zeros(n_exact, dtype=complex)])


def _section_ss(b: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, ...]:
    """State-space of one section ``b(s)/a(s)`` with monic ``a`` of degree 1 or 2."""
    order = a.size - 1
    b = np.concatenate([np.zeros(order + 1 - b.size), b])
    d = b[0]
    # strictly proper remainder: b - d a
    r = b - d * a
    if order == 1:
        A = np.array([[-a[1]]])
        B = np.array([[1.0]])
        C = np.array([[r[1]]])
    else:
        A = np.array([[0.0, 1.0], [-a[2], -a[1]]])
        B = np.array([[0.0], [1.0]])
        C = np.array([[r[2], r[1]]])
    return A, B, C, np.array([[d]])


def _series(systems: list[tuple[np.ndarray, ...]]) -> tuple[np.ndarray, ...]:
    """Series connection ``y = S_k(... S_1(u))`` of SISO state-space tuples."""
    A, B, C, D = systems[0]
    for A2, B2, C2, D2 in systems[1:]:
        n1, n2 = A.shape[0], A2.shape[0]
        A = np.block([[A, np.zeros((n1, n2))], [B2 @ C, A2]])
        B = np.vstack([B, B2 @ D])
        C = np.hstack([D2 @ C, C2])
        D = D2 @ D
    return A, B, C, D


def _balance(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, ...]:
    """Diagonal similarity that balances A, B, C (SLICOT TB01ID); keeps the block structure."""
    n = A.shape[0]
    _, a, b, c, _ = tb01id(n, B.shape[1], C.shape[0], 0.0, A.copy(), B.copy(), C.copy(), job="A")
    return a, b, c


def realize_zpk(
    zeros: np.ndarray, poles: np.ndarray, gain: float, *, balance: bool = True
) -> control.StateSpace:
    """A real, well-conditioned state-space realisation of ``k prod(s - z) / prod(s - p)``.

    Parameters
    ----------
    zeros, poles : array_like of complex
        Zeros and poles; complex ones must come in conjugate pairs. ``len(zeros) <= len(poles)``.
    gain : float
        The gain ``k`` (the ratio of the leading coefficients of numerator and denominator).
    balance : bool, optional
        Apply the diagonal scaling of SLICOT TB01ID (default True).

    Returns
    -------
    control.StateSpace
        Continuous time, order ``len(poles)``; its eigenvalues are the given poles to rounding.
    """
    z = np.atleast_1d(np.asarray(zeros, dtype=complex))
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    if z.size > p.size:
        raise ValueError(f"improper: {z.size} zeros > {p.size} poles")
    if p.size == 0:
        return control.ss([], [], [], [[float(gain)]])
    # zpk2sos pairs each pole pair with its nearest zeros; analog=True for s-domain sections
    sos = scipy.signal.zpk2sos(z, p, float(gain), pairing="minimal", analog=True)
    sections = []
    for row in sos:
        b, a = row[:3], row[3:]
        # zpk2sos pads first-order sections with a leading zero in analog mode
        if a[0] == 0.0:
            a, b = a[1:], b[1:]
        b = b / a[0]
        a = a / a[0]
        sections.append(_section_ss(np.trim_zeros(b, "f") if np.any(b) else np.zeros(1), a))
    A, B, C, D = _series(sections)
    if balance:
        A, B, C = _balance(A, B, C)
    return control.ss(A, B, C, D)


def realize_tf(numerator: np.ndarray, denominator: np.ndarray) -> control.StateSpace:
    """Realise ``num(s)/den(s)`` through its roots (never through a companion form).

    Parameters
    ----------
    numerator, denominator : array_like
        Coefficients in descending powers of s; ``deg num <= deg den``.

    Returns
    -------
    control.StateSpace
        See :func:`realize_zpk`.
    """
    num = np.trim_zeros(np.asarray(numerator, dtype=float), "f")
    den = np.trim_zeros(np.asarray(denominator, dtype=float), "f")
    if den.size == 0:
        raise ValueError("the denominator is zero")
    if num.size == 0:
        return realize_zpk([], polynomial_roots(den), 0.0)
    if num.size > den.size:
        raise ValueError(
            f"improper: numerator degree {num.size - 1} > denominator degree {den.size - 1}"
        )
    return realize_zpk(polynomial_roots(num), polynomial_roots(den), num[0] / den[0])
