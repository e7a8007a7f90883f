"""H-infinity norms of error systems, Hankel singular values and a-priori error bounds.

The error of a reduction that keeps the unstable part exactly is
G - G_r = (G_s + G_u) - (G_rs + G_u) = G_s - G_rs: the unstable parts cancel, so the
H-infinity norm of the error is that of the (stable) difference of the stable parts. It is computed
by python-control's ``linfnorm``, i.e. SLICOT AB13DD (Bruinsma-Steinbuch two-step Hamiltonian
iteration, relative tolerance 1e-10).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control
import numpy as np
import slycot

__all__ = [
    "HSV_BOUND_METHODS",
    "Reference",
    "balanced_bound",
    "hankel_singular_values",
    "hinf_norm",
    "realisation_error",
    "reference",
]

#: The methods whose error obeys 2 * (sum of the discarded Hankel singular values of the stable
#: part): balanced truncation (Enns, Glover), the Schur method (same transfer function as balanced
#: truncation), singular perturbation (Liu-Anderson), and the optimal Hankel-norm approximation with
#: the feedthrough kept (Glover: ||G - G_r - D0|| <= sum of the discarded values for some constant
#: D0, and ||D0|| <= that sum when G_r keeps G's D, hence twice the sum without D0).
HSV_BOUND_METHODS = ("balanced", "spa", "schur", "hankel", "pymor-bt")


def hinf_norm(sys: control.StateSpace, tol: float = 1e-10) -> float:
    """The H-infinity norm of a stable continuous-time system (SLICOT AB13DD via ``linfnorm``).

    A system without states is its feedthrough: the norm is the largest singular value of D.
    """
    if sys.nstates == 0:
        return float(np.linalg.norm(np.atleast_2d(sys.D), 2))
    gpeak, _ = control.linfnorm(sys, tol=tol)
    return float(gpeak)


def hankel_singular_values(sys: control.StateSpace) -> np.ndarray:
    """The Hankel singular values of a stable system, largest first (SLICOT AB09AD).

    AB09AD works on the Cholesky factors of the Gramians (square-root method), so small values are
    accurate, unlike eigenvalues of the product of the Gramians. (slycot does not wrap AB13AD.)
    """
    n = int(sys.nstates)
    if n == 0:
        return np.zeros(0)
    a = np.array(sys.A, dtype=float, order="F")
    b = np.array(sys.B, dtype=float, order="F")
    c = np.array(sys.C, dtype=float, order="F")
    with warnings.catch_warnings():  # AB09AD lowering nr to the minimal order is expected here
        warnings.simplefilter("ignore", slycot.exceptions.SlycotResultWarning)
        *_, hsv = slycot.ab09ad("C", "B", "N", n, b.shape[1], c.shape[0], a, b, c, nr=1)
    return np.asarray(hsv, dtype=float)


def balanced_bound(hsv: np.ndarray, stable_order: int) -> float:
    """2 * (sum of the Hankel singular values past ``stable_order``), counted once per state.

    Counting each value once per state (not once per distinct value) gives a bound no tighter than
    the classical one, so it is still a valid upper bound.
    """
    return float(2.0 * np.sum(np.asarray(hsv, dtype=float)[stable_order:]))


@dataclass(frozen=True)
class Reference:
    """What the errors of a model are measured against: its stable part, or a certified surrogate.

    Attributes
    ----------
    system : control.StateSpace
        The stable part with D (``order == n_stable``), or its balanced truncation to ``order``.
    order : int
        States of ``system``.
    margin : float
        ``||G_s - system||_inf <= margin``: 0 for the stable part itself, else 2 * (sum of the
        Hankel singular values past ``order``). By the triangle inequality every error measured
        against ``system`` is within ``margin`` of the true one.
    """

    system: control.StateSpace
    order: int
    margin: float


def reference(
    stable: control.StateSpace, direct_max: int = 150, rel_margin: float = 1e-12
) -> tuple[np.ndarray, Reference]:
    """The Hankel singular values of the stable part, and what its errors are measured against.

    Up to ``direct_max`` states the reference is the stable part itself (the error is exact up to
    AB13DD's tolerance). Above, AB13DD on the (n + r)-state error system costs seconds (n = 348)
    to a minute (n = 1006) per record, so the stable part is replaced by its balanced truncation
    at the smallest order k whose bound 2 * sum_{i > k} sigma_i is below ``rel_margin`` * sigma_1:
    every error is then known to within that margin. One AB09AD call (square-root balancing,
    order capped at 200) gives both the values and a balanced realisation, whose leading k states
    are the truncation of order k.
    Where k would pass that cap the stable part itself is the reference.

    Returns
    -------
    hsv : numpy.ndarray
        Hankel singular values, largest first.
    reference : Reference
    """
    n = int(stable.nstates)
    if n <= direct_max:
        return hankel_singular_values(stable), Reference(stable, n, 0.0)
    a = np.array(stable.A, dtype=float, order="F")
    b = np.array(stable.B, dtype=float, order="F")
    c = np.array(stable.C, dtype=float, order="F")
    cap = min(n - 1, 200)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", slycot.exceptions.SlycotResultWarning)
        nr, ar, br, cr, hsv = slycot.ab09ad(
            "C", "B", "N", n, b.shape[1], c.shape[0], a, b, c, nr=cap
        )
    hsv = np.asarray(hsv, dtype=float)
    tails = np.append(2.0 * np.cumsum(hsv[::-1])[::-1], 0.0)  # tails[k] = 2 sum_{i >= k}
    ok = np.nonzero(tails < rel_margin * hsv[0])[0]
    k = int(ok[0])
    if k > nr:
        return hsv, Reference(stable, n, 0.0)
    surrogate = control.ss(ar[:k, :k], br[:k, :], cr[:, :k], np.asarray(stable.D))
    return hsv, Reference(surrogate, k, float(tails[k]))


def realisation_error(reference_sys: control.StateSpace, other: control.StateSpace) -> float:
    """max |G(jw) - G'(jw)| / max |G(jw)| over 40 frequencies spanning the poles' moduli.

    A cheap check that two realisations of the same stable system agree (used on DPP's triangular
    realisation at full order).
    """
    poles = np.abs(np.linalg.eigvals(np.asarray(reference_sys.A)))
    poles = poles[poles > 0]
    lo, hi = (np.log10(poles.min()) - 1, np.log10(poles.max()) + 1) if poles.size else (-2, 2)
    w = np.logspace(lo, hi, 40)
    g = np.asarray(reference_sys(1j * w))
    h = np.asarray(other(1j * w))
    scale = float(np.max(np.abs(g)))
    return float(np.max(np.abs(g - h)) / scale) if scale > 0 else float(np.max(np.abs(h)))
