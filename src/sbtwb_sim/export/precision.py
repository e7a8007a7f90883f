"""Which realisation of a discrete controller survives single precision.

Four ways to hold the same discrete controller ``u = R(z) e``:

``"cascade"``
    The loop's state space (block-triangular cascade, TB01ID-balanced): form ``"ss"``.
``"schur"``
    The same state space in the real Schur basis of ``Ad`` (an orthogonal change of
    coordinates: quasi-triangular ``T``, so rounding ``T`` moves each eigenvalue by about its own
    rounding).
``"sos"``
    Second-order sections (form ``"sos"``), direct form II transposed.
``"direct"``
    One numerator and one denominator polynomial in ``z`` (the printed transfer function of
    eq. (7) carried to discrete time), direct form II transposed (``scipy.signal.lfilter``).

For each, :func:`rounded_poles` gives the poles of the coefficients rounded to a precision (the
eigenvalues or roots computed in float64 from the rounded numbers), :func:`response_error` the
relative error of the frequency response caused by that rounding alone, and :func:`replay` runs
a signal through the realisation in that precision's arithmetic (numpy/scipy; the exported C code
is run by :class:`sbtwb_sim.export.CompiledController`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal
from scipy.optimize import linear_sum_assignment

from ..discrete import DiscreteController
from .realize import Realization, discrete_sos

__all__ = [
    "REALIZATIONS",
    "direct_form",
    "lost_poles",
    "matched_pole_shift",
    "replay",
    "response_error",
    "rounded_poles",
    "schur_form",
]

REALIZATIONS = ("cascade", "schur", "sos", "direct")

SLOWEST_POLE_S = 100.0
"""A discrete pole with a longer time constant [s] is not checked by :func:`lost_poles`: over
any run its dynamics is that of an integrator, whatever the rounding does to it."""

LOST_SHIFT = 0.9
"""A pole is lost when rounding moves it by this share of its distance to ``z = 1`` or more
(onto 1, where a decaying mode becomes an integrator, or past it)."""


def schur_form(dc: DiscreteController) -> tuple[np.ndarray, ...]:
    """``(T, Z^T B, C Z, D)`` with ``A = Z T Z^T`` the real Schur decomposition (LAPACK)."""
    T, Z = scipy.linalg.schur(dc.A, output="real")
    return T, Z.T @ dc.B, dc.C @ Z, dc.D


def direct_form(dc: DiscreteController) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator in powers of ``z^-1``, multiplied out from the sections."""
    sos = discrete_sos(dc)
    b = np.array([1.0])
    a = np.array([1.0])
    for row in sos:
        b = np.convolve(b, row[:3])
        a = np.convolve(a, row[3:])
    return b, a


def _cast(x: np.ndarray, dtype: type) -> np.ndarray:
    return np.asarray(x, dtype=float).astype(dtype).astype(float)


def rounded_poles(kind: str, dc: DiscreteController, dtype: type = np.float32) -> np.ndarray:
    """The poles of a realisation whose coefficients are rounded to ``dtype``.

    Parameters
    ----------
    kind : {"cascade", "schur", "sos", "direct"}
        The realisation (module docstring).
    dc : DiscreteController
        The loop's discretised controller.
    dtype : numpy float type
        ``np.float32`` or ``np.float64``.

    Returns
    -------
    ndarray of complex
        Eigenvalues (state space) or polynomial roots (sections, direct form), computed in
        float64 from the rounded coefficients.
    """
    if kind == "cascade":
        return np.linalg.eigvals(_cast(dc.A, dtype))
    if kind == "schur":
        return np.linalg.eigvals(_cast(schur_form(dc)[0], dtype))
    if kind == "sos":
        sos = discrete_sos(dc)
        return np.concatenate([np.roots(_cast(row[3:], dtype)) for row in sos])
    if kind == "direct":
        return np.roots(_cast(direct_form(dc)[1], dtype))
    raise ValueError(f"unknown realisation {kind!r} (known: {', '.join(REALIZATIONS)})")


def matched_pole_shift(poles: np.ndarray, reference: np.ndarray) -> float:
    """The largest distance between matched poles (optimal one-to-one assignment)."""
    d = np.abs(np.asarray(poles)[:, None] - np.asarray(reference)[None, :])
    rows, cols = linear_sum_assignment(d)
    return float(d[rows, cols].max()) if d.size else 0.0


def _frequency_response(kind: str, dc: DiscreteController, dtype: type, z: np.ndarray):
    if kind in ("cascade", "schur"):
        A, B, C, D = (dc.A, dc.B, dc.C, dc.D) if kind == "cascade" else schur_form(dc)
        A, B, C, D = (_cast(m, dtype) for m in (A, B, C, D))
        n = A.shape[0]
        return np.array([(C @ np.linalg.solve(zk * np.eye(n) - A, B) + D)[0, 0] for zk in z])
    if kind == "sos":
        sos = _cast(discrete_sos(dc), dtype)
        h = np.ones_like(z)
        for row in sos:
            h *= np.polyval(row[:3], z) / np.polyval(row[3:], z)
        return h
    b, a = (_cast(p, dtype) for p in direct_form(dc))
    n = len(a) - 1
    return (
        np.polyval(b, z) / np.polyval(a, z)
        if len(b) == len(a)
        else np.polyval(np.concatenate([b, np.zeros(n + 1 - len(b))]), z) / np.polyval(a, z)
    )


def response_error(
    kind: str,
    dc: DiscreteController,
    dtype: type = np.float32,
    freqs_hz: np.ndarray | None = None,
) -> float:
    """Largest relative error of ``R(e^{jwT})`` caused by rounding the coefficients to ``dtype``.

    Parameters
    ----------
    kind, dc, dtype
        As :func:`rounded_poles`.
    freqs_hz : array_like, optional
        Where to look [Hz]; default 40 log-spaced points from 0.1 Hz to a tenth of the rate.

    Returns
    -------
    float
        ``max |H_rounded - H| / |H|`` against the loop's float64 state space.
    """
    if freqs_hz is None:
        freqs_hz = np.logspace(-1, np.log10(0.1 / dc.dt), 40)
    z = np.exp(2j * np.pi * np.asarray(freqs_hz) * dc.dt)
    ref = _frequency_response("cascade", dc, np.float64, z)
    got = _frequency_response(kind, dc, dtype, z)
    return float(np.max(np.abs(got - ref) / np.abs(ref)))


def replay(
    kind: str, dc: DiscreteController, e: np.ndarray, dtype: type = np.float32
) -> np.ndarray:
    """Run a signal through a realisation in ``dtype`` arithmetic (no clamp), from rest.

    State-space forms step ``x <- A x + B e`` with numpy arrays of ``dtype``; the sections run in
    ``scipy.signal.sosfilt``, the direct form in ``scipy.signal.lfilter`` (both DF2T, in
    ``dtype``).
    """
    e = np.asarray(e, dtype=float)
    if kind in ("cascade", "schur"):
        A, B, C, D = (dc.A, dc.B, dc.C, dc.D) if kind == "cascade" else schur_form(dc)
        A, B, C, D = (np.asarray(m, dtype=dtype) for m in (A, B[:, 0], C[0], D[0, 0]))
        x = np.zeros(A.shape[0], dtype=dtype)
        out = np.empty(len(e))
        with np.errstate(over="ignore", invalid="ignore"):
            for k, ek in enumerate(e.astype(dtype)):
                out[k] = float(C @ x + D * ek)
                x = A @ x + B * ek
        return out
    with np.errstate(over="ignore", invalid="ignore"):
        if kind == "sos":
            return scipy.signal.sosfilt(discrete_sos(dc).astype(dtype), e.astype(dtype)).astype(
                float
            )
        if kind == "direct":
            b, a = direct_form(dc)
            return scipy.signal.lfilter(b.astype(dtype), a.astype(dtype), e.astype(dtype)).astype(
                float
            )
    raise ValueError(f"unknown realisation {kind!r} (known: {', '.join(REALIZATIONS)})")


def lost_poles(r: Realization, precision: str) -> list[tuple[complex, complex]]:
    """The discrete poles that the exported coefficients, rounded to ``precision``, lose.

    The poles of the rounded coefficients (:func:`rounded_poles` of the realisation the C code
    holds: the state-space matrix for form ``"ss"``, the sections' denominators for ``"sos"``)
    are matched one to one to the float64 ones. A pole ``p`` is lost when its time constant
    ``-T / ln|p|`` is at most :data:`SLOWEST_POLE_S` and its rounded match ``q`` has
    ``|q - p| >= LOST_SHIFT |1 - p|``.

    Parameters
    ----------
    r : Realization
        The layout being exported.
    precision : {"float32", "float64"}
        The precision of the C coefficients.

    Returns
    -------
    list of (complex, complex)
        ``(p, q)`` for each lost pole, worst first (empty when none is lost).
    """
    dc = r.discrete
    if dc.order == 0:
        return []
    kind = "cascade" if r.form == "ss" else "sos"
    dtype = np.float32 if precision == "float32" else np.float64
    exact = rounded_poles(kind, dc, np.float64)
    rounded = rounded_poles(kind, dc, dtype)
    d = np.abs(rounded[:, None] - exact[None, :])
    rows, cols = linear_sum_assignment(d)
    distance = np.abs(1.0 - exact[cols])
    matters = distance * r.rate_hz >= 1.0 / SLOWEST_POLE_S
    shift = d[rows, cols]
    lost = matters & (shift >= LOST_SHIFT * distance)
    order = np.argsort(-(shift / np.where(distance > 0, distance, 1.0))[lost])
    pairs = [
        (complex(exact[c]), complex(rounded[q]))
        for q, c in zip(rows[lost], cols[lost], strict=True)
    ]
    return [pairs[i] for i in order]
