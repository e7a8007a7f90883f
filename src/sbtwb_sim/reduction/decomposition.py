"""Step 1 of every method: the additive decomposition into a stable and an unstable part.

``G(s) = G_s(s) + G_u(s) + D``. A pole is *stable* when the project's one pole classifier
(:func:`sbtwb_sim.poles.classify`) says so; every other pole (right half-plane, or in the axis
band: a simple pole within ``band * max(1, rho(A))`` of the imaginary axis, a pole of a cluster,
such as a split Jordan block, within ``100 sqrt(eps) max(1, rho(A))``) belongs to the unstable
part, which the reduction methods keep exactly. For eq. (7) (rho = 99.8) the simple band is 1e-6
and the cluster band 1.5e-4: its slowest genuine mode, -0.2023, stays stable and its near-origin
pair, 0 and -7.1e-15 (about +-1e-6 in random orthogonal coordinates), is kept.

The split is done in state space: an ordered real Schur form ``A = Z T Z^T`` with the stable
eigenvalues leading (LAPACK ``dgees`` through :func:`scipy.linalg.schur`), then the Sylvester
equation ``T11 X - X T22 = -T12`` (LAPACK ``dtrsyl`` on the triangular blocks) removes the
coupling. ``||X||_2`` measures how ill-conditioned the split is; it is recorded, and a warning is
issued above :data:`COUPLING_WARN`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dtrsyl

from ..errors import ReductionError
from ..poles import AXIS_BAND_REL, STABLE, axis_band, classify
from .checks import as_state_space

__all__ = [
    "COUPLING_WARN",
    "DEFAULT_BAND",
    "Decomposition",
    "block_diagonalise",
    "decompose",
    "stability_threshold",
]

DEFAULT_BAND = AXIS_BAND_REL
"""Relative width of the band around the imaginary axis that counts as unstable (see module doc)."""

COUPLING_WARN = 1e8
"""``||X||_2`` of the decoupling Sylvester solution above which the split is ill-conditioned."""


def stability_threshold(A: np.ndarray, band: float = DEFAULT_BAND) -> float:
    """The real-part threshold ``-band * max(1, rho(A))`` below which a pole is stable [1/s]:
    the simple axis band of :func:`sbtwb_sim.poles.axis_band`."""
    eigenvalues = np.linalg.eigvals(A) if A.size else np.zeros(0)
    return -axis_band(eigenvalues, band).simple


def block_diagonalise(
    T: np.ndarray, Z: np.ndarray, B: np.ndarray, C: np.ndarray, k: int
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...], float]:
    """Decouple the leading ``k`` states of an ordered real Schur form.

    Parameters
    ----------
    T, Z : ndarray
        ``A = Z T Z^T`` with ``T`` upper quasi-triangular; the first ``k`` diagonal positions hold
        the eigenvalues of the first part (a 2x2 block never straddles position ``k``).
    B, C : ndarray
        Input and output matrices in the original coordinates.
    k : int
        Size of the leading part.

    Returns
    -------
    first, second : tuple of ndarray
        ``(A1, B1, C1)`` with ``A1 = T[:k, :k]`` (quasi-triangular) and ``(A2, B2, C2)`` with
        ``A2 = T[k:, k:]``; ``C1 (sI - A1)^-1 B1 + C2 (sI - A2)^-1 B2 = C (sI - A)^-1 B``.
    coupling : float
        ``||X||_2`` of the Sylvester solution (0 when one part is empty).
    """
    Bt = Z.T @ B
    Ct = C @ Z
    n = T.shape[0]
    if k in (0, n):
        return (T[:k, :k], Bt[:k], Ct[:, :k]), (T[k:, k:], Bt[k:], Ct[:, k:]), 0.0
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    # T11 X - X T22 = scale * (-T12)
    X, scale, info = dtrsyl(T11, T22, -T12, trana="N", tranb="N", isgn=-1)
    if info < 0:  # pragma: no cover - argument error
        raise RuntimeError(f"dtrsyl argument {-info} is illegal")
    X = X / scale
    if not np.all(np.isfinite(X)):
        raise ReductionError(
            "the two parts share (numerically) the same eigenvalues; they cannot be separated",
            key="band",
        )
    coupling = float(np.linalg.norm(X, 2))
    B1 = Bt[:k] - X @ Bt[k:]
    C2 = Ct[:, :k] @ X + Ct[:, k:]
    return (T11, B1, Ct[:, :k]), (T22, Bt[k:], C2), coupling


@dataclass
class Decomposition:
    """``G(s) = stable(s) + unstable(s) + D``.

    Attributes
    ----------
    stable : control.StateSpace
        The stable part, strictly proper; its ``A`` is upper quasi-triangular (real Schur form).
    unstable : control.StateSpace
        The unstable part (right half-plane and the band around the imaginary axis), strictly
        proper; its ``A`` is upper quasi-triangular.
    D : ndarray
        The feedthrough of the whole system.
    band : float
        The relative band used.
    threshold : float
        The simple band's edge ``-band * max(1, rho(A))`` [1/s] (a clustered pole needs
        ``Re < -100 sqrt(eps) max(1, rho)`` to be stable; see :mod:`sbtwb_sim.poles`).
    coupling : float
        ``||X||_2`` of the decoupling Sylvester solution (large means an ill-conditioned split).
    """

    stable: control.StateSpace = field(repr=False)
    unstable: control.StateSpace = field(repr=False)
    D: np.ndarray
    band: float
    threshold: float
    coupling: float

    @property
    def n_unstable(self) -> int:
        """Number of unstable (and marginal) poles."""
        return self.unstable.nstates

    @property
    def n_stable(self) -> int:
        """Number of stable poles."""
        return self.stable.nstates

    @property
    def unstable_poles(self) -> np.ndarray:
        """Poles of the unstable part [1/s]."""
        return np.linalg.eigvals(self.unstable.A) if self.n_unstable else np.zeros(0, dtype=complex)

    @property
    def stable_poles(self) -> np.ndarray:
        """Poles of the stable part [1/s]."""
        return np.linalg.eigvals(self.stable.A) if self.n_stable else np.zeros(0, dtype=complex)


def _check_band(band: Any) -> float:
    if isinstance(band, bool) or not isinstance(band, int | float | np.floating | np.integer):
        raise ReductionError("the band must be a number", key="band", value=band)
    band = float(band)
    if not np.isfinite(band) or band < 0.0 or band >= 1.0:
        raise ReductionError("the band must be finite and in [0, 1)", key="band", value=band)
    return band


def decompose(sys: Any, band: float = DEFAULT_BAND) -> Decomposition:
    """Split a system into its stable and unstable parts (see the module docstring).

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous time.
    band : float, optional
        Relative band around the imaginary axis counted as unstable (default :data:`DEFAULT_BAND`).

    Returns
    -------
    Decomposition

    Raises
    ------
    ReductionError
        Bad system (see :func:`~sbtwb_sim.reduction.checks.as_state_space`) or band.
    """
    band = _check_band(band)
    ss = as_state_space(sys)
    n, m, p = ss.nstates, ss.ninputs, ss.noutputs
    A, B, C, D = (np.asarray(getattr(ss, k), dtype=float) for k in "ABCD")
    threshold = stability_threshold(A, band)
    if n == 0:
        empty = control.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), np.zeros((p, m)))
        return Decomposition(empty, empty, D.copy(), band, threshold, 0.0)
    ev = np.linalg.eigvals(A)
    labels, _ = classify(ev, band)

    def is_stable(re: float, im: float) -> bool:
        return bool(labels[int(np.argmin(np.abs(ev - complex(re, im))))] == STABLE)

    try:
        T, Z, k = scipy.linalg.schur(A, output="real", sort=is_stable)
    except (scipy.linalg.LinAlgError, ValueError) as exc:
        raise ReductionError(
            f"the ordered Schur form failed ({exc}); poles lie too close to the band's edge",
            key="band",
            value=band,
        ) from None
    (A1, B1, C1), (A2, B2, C2), coupling = block_diagonalise(T, Z, B, C, int(k))
    if coupling > COUPLING_WARN:
        warnings.warn(
            f"ill-conditioned stable/unstable split: ||X|| = {coupling:.3g} (poles close to the "
            f"band's edge {threshold:.3g}); consider another band",
            RuntimeWarning,
            stacklevel=2,
        )
    zero_d = np.zeros((p, m))
    return Decomposition(
        stable=control.ss(A1, B1, C1, zero_d),
        unstable=control.ss(A2, B2, C2, zero_d),
        D=D.copy(),
        band=band,
        threshold=threshold,
        coupling=coupling,
    )
