"""The one pole classifier: stable, marginal (on the imaginary axis) or unstable.

Every part of the project that sorts poles by the sign of their real part (the reduction's
stable/unstable split, the closed-loop verdict, the paper's report and tables) uses
:func:`classify`, so they cannot disagree. A pole is *marginal* when it lies in the **axis band**:

- a simple pole: ``|Re lambda| <= AXIS_BAND_REL * s``;
- a pole of a *cluster* (another eigenvalue within ``2 w`` of it) near the axis:
  ``|Re lambda| <= w``, ``w = CLUSTER_BAND_FACTOR * sqrt(eps) * s``;

with the scale ``s = max(1, rho)``, ``rho`` the spectral radius [1/s]. The second rule is there
because round-off moves the eigenvalues of a defective cluster by the square root of machine
epsilon, not by epsilon: eq. (7)'s double pole at the origin (a 2x2 Jordan block) splits to
about +-1e-6 (real or imaginary) under a random orthogonal change of coordinates, 100 times the
simple band (1e-8 x 99.8), and well inside the cluster band (1.5e-6 x 99.8 = 1.5e-4), which stays
three orders of magnitude away from eq. (7)'s slowest genuine mode, -0.2023. Every other pole is
stable (``Re < 0``) or unstable (``Re > 0``).

A pole counts as *real* (it has no conjugate partner) when ``|Im lambda| <= REAL_REL *
max(1, |lambda|)`` (:func:`is_real`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "AXIS_BAND_REL",
    "CLUSTER_BAND_FACTOR",
    "MARGINAL",
    "REAL_REL",
    "STABLE",
    "UNSTABLE",
    "AxisBand",
    "axis_band",
    "classify",
    "is_real",
]

AXIS_BAND_REL = 1e-8
"""Relative half-width of the axis band for a simple pole (times ``max(1, rho)``)."""

CLUSTER_BAND_FACTOR = 100.0
"""The cluster band's half-width in units of ``sqrt(eps) max(1, rho)``."""

REAL_REL = 1e-8
"""Relative bound on ``|Im lambda|`` below which a pole is real (times ``max(1, |lambda|)``)."""

STABLE, MARGINAL, UNSTABLE = "stable", "marginal", "unstable"


@dataclass(frozen=True)
class AxisBand:
    """The axis band of a set of eigenvalues.

    Attributes
    ----------
    simple : float
        Half-width for a simple pole [1/s].
    cluster : float
        Half-width for a pole of a cluster (possibly defective) [1/s].
    scale : float
        ``max(1, rho)`` [1/s].
    """

    simple: float
    cluster: float
    scale: float


def axis_band(eigenvalues: np.ndarray, band_rel: float = AXIS_BAND_REL) -> AxisBand:
    """The axis band of ``eigenvalues`` (module docstring)."""
    ev = np.asarray(eigenvalues, dtype=complex)
    scale = max(1.0, float(np.max(np.abs(ev)))) if ev.size else 1.0
    simple = float(band_rel) * scale
    cluster = max(simple, CLUSTER_BAND_FACTOR * float(np.sqrt(np.finfo(float).eps)) * scale)
    return AxisBand(simple=simple, cluster=cluster, scale=scale)


def on_axis(eigenvalues: np.ndarray, band: AxisBand) -> np.ndarray:
    """Boolean mask of the eigenvalues in the axis band."""
    ev = np.asarray(eigenvalues, dtype=complex)
    re = np.abs(ev.real)
    mask = re <= band.simple
    near = np.flatnonzero((re <= band.cluster) & ~mask)
    for i in near:
        others = np.delete(ev, i)
        if others.size and np.min(np.abs(others - ev[i])) <= 2.0 * band.cluster:
            mask[i] = True
    return mask


def classify(
    eigenvalues: np.ndarray, band_rel: float = AXIS_BAND_REL
) -> tuple[np.ndarray, AxisBand]:
    """Label every eigenvalue ``"stable"``, ``"marginal"`` or ``"unstable"``.

    Parameters
    ----------
    eigenvalues : array of complex
        All eigenvalues of one matrix (the clusters and the scale are found among them) [1/s].
    band_rel : float
        Relative half-width of the simple band (default :data:`AXIS_BAND_REL`).

    Returns
    -------
    labels : ndarray of str
    band : AxisBand
    """
    ev = np.asarray(eigenvalues, dtype=complex).ravel()
    band = axis_band(ev, band_rel)
    axis = on_axis(ev, band)
    labels = np.where(ev.real < 0, STABLE, UNSTABLE).astype(object)
    labels[axis] = MARGINAL
    return labels.astype(str), band


def is_real(pole: complex, rel: float = REAL_REL) -> bool:
    """Whether ``pole`` counts as real: ``|Im| <= rel * max(1, |pole|)`` (module docstring)."""
    z = complex(pole)
    return abs(z.imag) <= rel * max(1.0, abs(z))
