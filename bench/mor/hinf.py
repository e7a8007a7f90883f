"""H-infinity norms of error systems, Hankel singular values and a-priori error bounds.

The error of a reduction that keeps the unstable part exactly is
G - G_r = (G_s + G_u) - (G_rs + G_u) = G_s - G_rs: the unstable parts cancel, so the
H-infinity norm of the error is that of the (stable) difference of the stable parts. It is computed
by python-control's ``linfnorm``, i.e. SLICOT AB13DD (Bruinsma-Steinbuch two-step Hamiltonian
iteration, relative tolerance 1e-10).
"""

from __future__ import annotations

import control
import numpy as np
import slycot

__all__ = ["HSV_BOUND_METHODS", "balanced_bound", "hankel_singular_values", "hinf_norm"]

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
    *_, hsv = slycot.ab09ad("C", "B", "N", n, b.shape[1], c.shape[0], a, b, c, nr=1)
    return np.asarray(hsv, dtype=float)


def balanced_bound(hsv: np.ndarray, stable_order: int) -> float:
    """2 * (sum of the Hankel singular values past ``stable_order``), counted once per state.

    Counting each value once per state (not once per distinct value) gives a bound no tighter than
    the classical one, so it is still a valid upper bound.
    """
    return float(2.0 * np.sum(np.asarray(hsv, dtype=float)[stable_order:]))
