"""The dominant-pole-preserving reduction (DPP) of Section V.B as printed, on the stable part.

``method="dpp"`` is the algorithm as the paper prints it; ``method="dpp-front"`` is a
position-independent variant of its Step 3 (below); ``method="dpp-real"``
(:mod:`sbtwb_sim.reduction.dpp_real`) is this project's earlier real-block variant.

Step 2, the triangular realisation. Step 2.1 is the *complex* Schur form ``A_s = U Delta U^H``
(LAPACK ``zgees`` through :func:`scipy.linalg.schur`, ``output="complex"``). The paper does not
say in which coordinates; the order of the poles on ``Delta``'s diagonal (Step 3's starting
order, which decides its ranking, below) depends on them. ``zgees`` therefore runs on the stable
part in its *controller-Hessenberg form* (:func:`controller_hessenberg`): the orthogonal basis
whose first vector is ``b / ||b||`` (``b`` the first column of ``B_s``) and in which ``A_s`` is
upper Hessenberg, the Gram-Schmidt basis of the Krylov sequence ``b, A_s b, ...``. It is the
orthogonal, well-conditioned counterpart of the companion realisation MATLAB's ``ss(tf(...))``
gives, never drops a state, and is unique up to signs when ``(A_s, b)`` is controllable, so
DPP's result does **not depend on the caller's orthogonal coordinates**: Step 1 (an orthogonal
Schur basis of the stable subspace), this form, ``zgees``, ``ztrexc`` and Step 4 are all
invariant under ``x -> P x``, ``P`` orthogonal. It is **not** invariant under a general
(non-orthogonal) similarity, which changes the Krylov basis's orthonormalisation. The starting
order is whatever ``zgees`` returns for that Hessenberg matrix; nothing is sorted. For eq. (7) it
is -99.8, -35.3, -6.73 +- 3.32j, -8.40 +- 1.22j, -0.202, ...; in the block lower-triangular
cascade :func:`~sbtwb_sim.controllers.load` builds, ``zgees`` on Step 1's real Schur form
returns -35.3 first, and Step 3 then ranks -35.3 first: that choice stays available for
diagnostics as ``coordinates="given"`` (:func:`starting_form`). Step 4 needs *a* real Schur form
of the stable part (the kept part does not depend on its order): Step 1's (the stable part as
it arrives, in real Schur form), with the complex Schur vectors of the Hessenberg matrix
expressed in its basis. Steps 2.2 to 2.5 give
``(R Delta R^-1, R U^H B, C U R^-1)``, ``Q = R^H R`` the observability Gramian of
``(Delta, C U)``: an upper-triangular realisation whose observability Gramian is ``I`` (output
normal). Three routes compute it:

- ``"closed-form"`` (one output): in an output-normal upper-triangular realisation
  ``A + A^H + C^H C = 0`` gives ``a_ij = -conj(c_i) c_j`` (i < j) and ``|c_i|^2 = 2 |Re a_ii|``,
  so ``A`` and ``C`` follow from the poles and their order alone, up to a diagonal unitary
  (fixed here by ``c_i > 0``). ``B = R U^H B`` needs ``R`` only as a product, and in the gauge of
  that closed form ``R`` (up to the diagonal unitary) is the solution ``X`` of the triangular
  Sylvester equation ``A^H X + X Delta + C^H (C_s U) = 0`` (LAPACK ``ztrsyl``): if
  ``X Delta = A X`` and ``C X = C_s U``, then ``A^H X + X Delta + C^H C X = 0``. No ``R^-1`` is
  formed, so the realisation stays exact where the Gramian is numerically singular.
- ``"recursive"`` (several outputs, the default there): the same equations solved column by
  column. With the columns before ``j`` known, column ``j`` of ``A^H X + X Delta + C^H (C_s U)
  = 0`` above the diagonal is a lower-triangular system ``(A_j^H + lambda_j I) x = -(X_j
  Delta_{:j,j} + C_j^H (C_s U)_j)`` for ``x = X_{:j,j}``; then ``y = (C_s U)_j - C_j x``,
  ``X_jj = ||y|| / sqrt(2 |Re lambda_j|)``, ``c_j = y / X_jj`` (so ``||c_j||^2 = 2 |Re
  lambda_j|``, the diagonal unitary fixed by ``X_jj > 0``) and ``a_ij = -c_i^H c_j``. ``A`` is
  output normal by construction and no ``R^-1`` is formed; ``R`` (SB03OD on the real Schur
  form) is still computed, for Step 4's projection.
- ``"cholesky"`` (for comparison): ``R`` from Hammarling's method (SLICOT SB03OD on the real
  Schur form) and a QR factorisation after the change of basis to the complex Schur vectors,
  then the triangular solves of ``T = U R^-1``.

Step 3, greedy reordering. Each pole has its own position and its own H-infinity dominance index
``R_i = ||c_i b_i||_2 / |Re lambda_i|`` (Step 3.1, taken at its *current* position). The largest
is moved to the front of the trailing, not yet ordered part by unitary swaps (LAPACK ``ztrexc``;
the rows of ``C`` and of ``B^H`` ride along as its "Q"), and its conjugate, where it has one, right
behind it (Step 3.3); the procedure repeats on the rest (Step 3.6). The swaps are unitary, so the
Gramian stays ``I``.

The index of a pole depends on its position: the leading ``k`` states of an output-normal
triangular realisation are determined by the *set* of their poles, and the index at position
``k`` by that set and the pole there. At the front ``|c_1|^2 = 2 |Re lambda_1|`` and the index is
``2 |G_s(-conj(lambda_1))|``. Which pole ranks first therefore depends on the starting order.
``dpp-front`` removes that dependence: each remaining candidate's index is evaluated as if it had
been moved to the front of the trailing part (``||C_2 z|| ||z^H B_2|| / |Re lambda|``, ``z`` the
unit eigenvector of the trailing triangular block: the first column of the unitary that would
move it there), and the largest is moved there.

Step 4 keeps the leading ``r`` states. Their poles are closed under conjugation (a pair is never
split; an order that would split one is an error naming the valid orders), so the kept part has
a real realisation: the result is the real output-normal quasi-triangular realisation of the same
kept poles (``A_r``, ``C_r`` in closed form, 2x2 blocks for pairs) with ``B_r = X_r B_s``,
``A_r^T X_r + X_r A_s + C_r^T C_s = 0`` (LAPACK ``dtrsyl``). In exact arithmetic it has the
transfer function of the complex truncation, whatever order the kept poles have among
themselves (the kept part is the Q-orthogonal projection onto their invariant subspace). With
several outputs the same projection is computed in real arithmetic: the real invariant subspace
of the kept poles (LAPACK ``dtrsen``) and the Q-orthogonal projection onto it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dtrsen, dtrsyl, ztrexc, ztrsyl

from ..errors import ReductionError
from ..poles import REAL_REL, is_real
from .base import Reductor
from .checks import check_cut
from .dpp_real import truncate_keeping as real_truncate_keeping
from .gramians import observability_factor, unobservable_error
from .result import StableReduction
from .triangular import ensure_schur, standardise_blocks

__all__ = [
    "COORDINATES",
    "INDEX_NAME",
    "REAL_TOL",
    "ROUTES",
    "STEP2_RTOL",
    "VARIANTS",
    "DPPFrontReductor",
    "DPPReductor",
    "DppOrdering",
    "closed_form",
    "complex_realisation",
    "controller_hessenberg",
    "front_indices",
    "output_normal_residual",
    "prepare",
    "real_closed_form",
    "starting_form",
    "truncate",
    "truncate_keeping",
]

INDEX_NAME = "H-infinity dominance index"

COORDINATES = ("hessenberg", "given")
"""Where Step 2.1's complex Schur form is computed (:func:`starting_form`)."""

VARIANTS = ("current", "front")
"""Step 3's index: at the pole's current position (the paper's) or as if moved to the front."""

#: Largest accepted output-normal residual of the kept part (see :func:`output_normal_residual`):
#: a breakdown check, not an accuracy target (the residuals found: bench/README.md).
STEP2_RTOL = 1e-6

ROUTES = ("closed-form", "recursive", "cholesky")
"""Step 2's routes (:func:`complex_realisation`)."""

REAL_TOL = REAL_REL
"""A pole with ``|Im| <= REAL_TOL * max(1, |lambda|)`` counts as real (it has no conjugate); the
project's one rule, :func:`sbtwb_sim.poles.is_real`."""


@dataclass
class DppOrdering:
    """The stable part after Steps 2 and 3: everything Step 4 needs for any order.

    Attributes
    ----------
    A, B, C : ndarray
        The reordered complex output-normal upper-triangular realisation.
    sizes : list of int
        Per ranked unit: 1 (a real pole) or 2 (a pole and its conjugate right behind it).
    indices : ndarray
        The index of each unit when it was selected.
    poles : ndarray
        One pole per unit (a pair once, Im > 0).
    T, Bs, Cs : ndarray
        The stable part in (standard) real Schur form, for the real realisation of Step 4.
    route : str
        ``"closed-form"``, ``"recursive"`` or ``"cholesky"``.
    variant : str
        ``"current"`` (the paper) or ``"front"``.
    start_poles : ndarray
        The diagonal of the triangular realisation before Step 3 (the starting order).
    diagnostics : dict
        ``step2_residual`` (output-normal residual of the whole realisation) and, for the closed
        form, ``x_lower`` (the strictly lower part of ``X``, relative; zero in exact arithmetic).
    R : ndarray or None
        The real Cholesky factor of the Gramian on ``T`` (several outputs: the recursive and
        Cholesky routes), for Step 4's projection.
    coordinates : str
        Where Step 2.1's ``zgees`` ran: ``"hessenberg"`` or ``"given"`` (:func:`starting_form`).
    """

    A: np.ndarray = field(repr=False)
    B: np.ndarray = field(repr=False)
    C: np.ndarray = field(repr=False)
    sizes: list[int]
    indices: np.ndarray
    poles: np.ndarray
    T: np.ndarray = field(repr=False)
    Bs: np.ndarray = field(repr=False)
    Cs: np.ndarray = field(repr=False)
    route: str
    variant: str
    start_poles: np.ndarray = field(repr=False)
    diagnostics: dict[str, float] = field(default_factory=dict)
    R: np.ndarray | None = field(repr=False, default=None)
    coordinates: str = "hessenberg"

    @property
    def cuts(self) -> list[int]:
        """Valid numbers of kept stable states (0 and the cumulative unit sizes)."""
        return [0, *np.cumsum(self.sizes).astype(int).tolist()]


def closed_form(poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The complex output-normal upper-triangular ``(A, C)`` (one output) with these poles.

    ``a_ii = lambda_i``, ``c_i = sqrt(2 |Re lambda_i|) > 0``, ``a_ij = -c_i c_j`` for i < j.
    """
    lam = np.asarray(poles, dtype=complex)
    c = np.sqrt(2.0 * np.abs(lam.real))
    A = np.triu(-np.outer(c, c), 1).astype(complex)
    A[np.diag_indices(lam.size)] = lam
    return np.asfortranarray(A), c[None, :].astype(complex)


def real_closed_form(sizes: list[int], poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The real output-normal quasi-triangular ``(A, C)`` (one output) of these units.

    A real pole ``alpha`` is the 1x1 block ``alpha`` with ``c = sqrt(-2 alpha)``; a pair
    ``alpha +- i omega`` the standard block ``[[alpha, alpha + |lambda|], [alpha - |lambda|,
    alpha]]`` with ``c = (sqrt(-2 alpha), sqrt(-2 alpha))``; above the blocks ``a_ij = -c_i c_j``.
    Then ``A + A^T + C^T C = 0``.
    """
    n = int(sum(sizes))
    c = np.zeros(n)
    diag = []
    i = 0
    for z, lam in zip(sizes, poles, strict=True):
        alpha = float(np.real(lam))
        c[i : i + z] = np.sqrt(-2.0 * alpha)
        diag.append((i, z, alpha, abs(complex(lam))))
        i += z
    A = np.triu(-np.outer(c, c), 1)
    for i, z, alpha, mod in diag:
        if z == 1:
            A[i, i] = alpha
        else:
            A[i : i + 2, i : i + 2] = [[alpha, alpha + mod], [alpha - mod, alpha]]
    return np.asfortranarray(A), c[None, :]


def output_normal_residual(A: np.ndarray, C: np.ndarray) -> float:
    """``||A + A^H + C^H C||_F / ||diag(A)||``: how far triangular ``(A, C)`` is from output normal.

    Zero in exact arithmetic for every leading part of DPP's realisation. Computed through an
    ill-conditioned ``R^-1`` it fails by orders of magnitude: the breakdown check.
    """
    if A.shape[0] == 0:
        return 0.0
    scale = float(np.linalg.norm(np.diag(A)))
    if scale == 0.0:
        return 0.0
    return float(np.linalg.norm(A + A.conj().T + C.conj().T @ C)) / scale


def _real_schur(stable: control.StateSpace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A0, B0, C0 = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
    T, Bs, Cs, _V = _standard_schur(A0, B0, C0)
    return T, Bs, Cs


def _standard_schur(
    A: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(T, V^T B, C V, V)`` with ``T = V^T A V`` in standard real Schur form.

    A matrix already in real Schur form (Step 1's stable part) is kept (no ``dgees``).
    """
    T, U = ensure_schur(A)
    T = np.array(T, order="F")
    m = B.shape[1]
    rows = np.hstack([U.T @ B, U.T])  # the rows of V^T ride along the block rotations
    Cs = C @ U
    standardise_blocks(T, rows, Cs)
    return T, rows[:, :m].copy(), Cs, rows[:, m:].T.copy()


def controller_hessenberg(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The controller-Hessenberg form ``H = U^T A U`` of ``(A, B)``: DPP's Step 2.1 basis.

    ``U`` is orthogonal, its first column is ``b / ||b||`` (``b`` the first column of ``B``) and
    ``H`` is upper Hessenberg: a Householder reflector ``H0`` with ``H0 b = -+||b|| e_1``, then
    the Hessenberg reduction of ``H0 A H0`` (LAPACK ``dgehrd``/``dorghr`` through
    :func:`scipy.linalg.hessenberg`), whose orthogonal factor keeps ``e_1``; ``U = H0 Q``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)

    Returns
    -------
    H : ndarray, shape (n, n)
        Upper Hessenberg.
    U : ndarray, shape (n, n)
        Orthogonal; ``U^T B`` has its first column along ``e_1``.

    Notes
    -----
    The columns of ``U`` are the Gram-Schmidt orthonormalisation of the Krylov sequence ``b, A b,
    A^2 b, ...``, so for ``(P^T A P, P^T B)`` with ``P`` orthogonal the result is ``D H D`` with
    ``D`` a diagonal of signs: unique up to signs when ``(A, b)`` is controllable (``H``
    unreduced). A general similarity changes it. With ``b = 0`` the reflector is ``I``.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 0))
    b = np.asarray(B, dtype=float)[:, 0] if B.shape[1] else np.zeros(n)
    norm = float(np.linalg.norm(b))
    H0 = np.eye(n)
    if norm > 0.0:
        v = b.copy()
        v[0] += np.copysign(norm, b[0])  # no cancellation: H0 b = -sign(b_0) ||b|| e_1
        H0 -= (2.0 / float(v @ v)) * np.outer(v, v)
    H, Q = scipy.linalg.hessenberg(H0 @ A @ H0, calc_q=True)
    return np.asarray(H), H0 @ Q


def starting_form(
    stable: control.StateSpace, coordinates: str = "hessenberg"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step 2.1: the complex Schur form of the stable part and a real Schur form for Step 4.

    Parameters
    ----------
    stable : control.StateSpace
        The stable part.
    coordinates : str
        ``"hessenberg"`` (default): ``zgees`` on the controller-Hessenberg form
        (:func:`controller_hessenberg`), so the result does not depend on the caller's
        orthogonal coordinates. ``"given"`` (diagnostics): ``zgees`` on the stable part's real
        Schur form as Step 1 returns it (the order depends on the caller's realisation).

    Returns
    -------
    T, Bs, Cs : ndarray
        The stable part in standard real Schur form (``T = V^T A_s V``).
    Delta : ndarray
        Complex upper triangular, its diagonal in the order ``zgees`` returns.
    W : ndarray
        Unitary, relative to ``T``'s basis: ``T = W Delta W^H``.
    """
    if coordinates not in COORDINATES:
        raise ReductionError(
            f"unknown DPP coordinates (known: {', '.join(COORDINATES)})",
            key="coordinates",
            value=coordinates,
        )
    A0, B0, C0 = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
    if coordinates == "given":
        T, Bs, Cs, _V = _standard_schur(A0, B0, C0)
        Delta, W = scipy.linalg.schur(T.astype(complex), output="complex")
        return T, Bs, Cs, np.asfortranarray(np.triu(Delta)), W
    H, U = controller_hessenberg(A0, B0)
    Delta, Wh = scipy.linalg.schur(H.astype(complex), output="complex")  # H = Wh Delta Wh^H
    # Step 4's real Schur form: Step 1's (T = V^T A_s V, no second dgees), so A_s = U H U^T
    # gives T = (V^T U Wh) Delta (V^T U Wh)^H
    T, Bs, Cs, V = _standard_schur(A0, B0, C0)
    return T, Bs, Cs, np.asfortranarray(np.triu(Delta)), V.T @ (U @ Wh)


def complex_realisation(
    T: np.ndarray,
    Bs: np.ndarray,
    Cs: np.ndarray,
    route: str | None = None,
    schur: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, dict[str, float], np.ndarray | None]:
    """Step 2 on a stable part in real Schur form: the complex output-normal triangular form.

    Parameters
    ----------
    T, Bs, Cs : ndarray
        The stable part with ``T`` in standard real Schur form.
    route : str, optional
        ``"closed-form"`` (one output only), ``"recursive"`` or ``"cholesky"``; default: the
        closed form for one output, the recursive route for several.
    schur : (Delta, W), optional
        The complex Schur form to use, ``T = W Delta W^H`` (:func:`starting_form`); default:
        ``zgees`` on ``T``.

    Returns
    -------
    A, B, C : ndarray
        Complex, ``A`` upper triangular (Fortran order), ``A + A^H + C^H C = 0``; the diagonal is
        ``Delta``'s (by default in the order ``zgees`` returns for ``T``).
    route : str
    diagnostics : dict
    R : ndarray or None
        The real Cholesky factor (SB03OD) on the recursive and Cholesky routes.
    """
    q = Cs.shape[0]
    if route is None:
        route = "closed-form" if q == 1 else "recursive"
    if route not in ROUTES:
        raise ReductionError("unknown step-2 route", key="route", value=route)
    if route == "closed-form" and q != 1:
        raise ReductionError("the closed form needs a single output", key="route", value=route)
    if schur is None:
        Delta, W = scipy.linalg.schur(T.astype(complex), output="complex")
        Delta = np.asfortranarray(np.triu(Delta))
    else:
        Delta, W = schur
    lam = np.diag(Delta).copy()
    CW = Cs @ W
    diagnostics: dict[str, float] = {}
    R = None
    if route == "closed-form":
        A, C = closed_form(lam)
        # A^H X + X Delta = -C^H (Cs W)
        X, scale, info = ztrsyl(A, Delta, -(C.conj().T @ CW), trana="C", tranb="N", isgn=1)
        if info < 0:  # pragma: no cover - argument error
            raise RuntimeError(f"ztrsyl argument {-info} is illegal")
        X = X / scale
        if not np.all(np.isfinite(X)):
            raise unobservable_error()
        B = X @ (W.conj().T @ Bs)
        norm = float(np.linalg.norm(X))
        diagnostics["x_lower"] = float(np.linalg.norm(np.tril(X, -1))) / norm if norm else 0.0
    elif route == "recursive":
        A, C, X = _recursive(Delta, CW)
        B = X @ (W.conj().T @ Bs)
        R = observability_factor(T, Cs)
    else:
        R = observability_factor(T, Cs)
        Rc = np.linalg.qr(R @ W, mode="r")
        d = np.diag(Rc)
        if np.any(d == 0.0):
            raise unobservable_error()
        Rc = (np.conj(d / np.abs(d)))[:, None] * Rc  # positive real diagonal
        A = scipy.linalg.solve_triangular(Rc, (Rc @ Delta).T, trans="T", lower=False).T
        A = np.asfortranarray(np.triu(A))
        C = scipy.linalg.solve_triangular(Rc, CW.T, trans="T", lower=False).T
        B = Rc @ (W.conj().T @ Bs)
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(C))):
            raise unobservable_error()
    diagnostics["step2_residual"] = output_normal_residual(A, C)
    return A, B, C, route, diagnostics, R


def _recursive(Delta: np.ndarray, CW: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``"recursive"`` route: output-normal ``(A, C)`` and ``X`` column by column.

    ``X Delta = A X``, ``C X = CW``, ``A + A^H + C^H C = 0``, ``A`` and ``X`` upper triangular,
    ``X`` with a positive diagonal (module docstring).
    """
    n, q = Delta.shape[0], CW.shape[0]
    A = np.zeros((n, n), dtype=complex, order="F")
    C = np.zeros((q, n), dtype=complex)
    X = np.zeros((n, n), dtype=complex)
    for j in range(n):
        lam = complex(Delta[j, j])
        y = CW[:, j].astype(complex)
        if j:
            M = A[:j, :j].conj().T + lam * np.eye(j)
            rhs = -(X[:j, :j] @ Delta[:j, j] + C[:, :j].conj().T @ CW[:, j])
            x = scipy.linalg.solve_triangular(M, rhs, lower=True, check_finite=False)
            X[:j, j] = x
            y = y - C[:, :j] @ x
        norm = float(np.linalg.norm(y))
        if not (np.isfinite(norm) and norm > 0.0):
            raise unobservable_error()
        scale = np.sqrt(2.0 * abs(lam.real))
        X[j, j] = norm / scale
        C[:, j] = y * (scale / norm)
        A[:j, j] = -(C[:, :j].conj().T @ C[:, j])
        A[j, j] = lam
    return A, C, X


class _Riding:
    """The triangular ``A`` with the rows of ``C`` and ``B^H`` riding along ``ztrexc``'s "Q"."""

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> None:
        n = A.shape[0]
        self.q, self.p = C.shape[0], B.shape[1]
        self.h = self.q + self.p
        self.A = np.array(A, dtype=complex, order="F")
        self.ride = self.h <= n
        if self.ride:
            self.M = np.zeros((n, n), dtype=complex, order="F")
            self.M[: self.q] = C
            self.M[self.q : self.h] = B.conj().T
        else:  # tiny n with many channels: accumulate Z and apply it on demand
            self.M = np.asfortranarray(np.eye(n, dtype=complex))
            self.W0 = np.vstack([C, B.conj().T])

    def rows(self, lo: int = 0, hi: int | None = None) -> np.ndarray:
        """The rows of ``C`` and ``B^H`` for columns ``lo:hi``."""
        if self.ride:
            return self.M[: self.h, lo:hi]
        return self.W0 @ self.M[:, lo:hi]

    def move(self, ifst: int, ilst: int) -> None:
        """Move the pole at ``ifst`` to ``ilst`` (0-based) by unitary swaps (``ztrexc``)."""
        if ifst == ilst:
            return
        lam = complex(self.A[ifst, ifst])
        self.A, self.M, info = ztrexc(
            self.A, self.M, ifst + 1, ilst + 1, overwrite_a=1, overwrite_q=1
        )
        if info != 0:  # pragma: no cover - ztrexc has no failure mode for distinct poles
            raise ReductionError(
                f"reordering the Schur form failed (ztrexc, near {lam:.6g})", key="sys"
            )

    def indices(self, lo: int) -> np.ndarray:
        """``||c_i|| ||b_i|| / |Re lambda_i|`` at every position from ``lo`` on."""
        rows = self.rows(lo)
        cn = np.linalg.norm(rows[: self.q], axis=0)
        bn = np.linalg.norm(rows[self.q :], axis=0)
        return cn * bn / np.abs(np.diag(self.A)[lo:].real)

    def BC(self) -> tuple[np.ndarray, np.ndarray]:
        rows = self.rows()
        return rows[self.q :].conj().T.copy(), rows[: self.q].copy()


def front_indices(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Each pole's index as if moved to the front of the triangular realisation ``(A, B, C)``.

    Moving ``lambda_j`` to the front by a unitary ``Z`` makes ``Z e_1`` the unit right
    eigenvector ``z`` of ``A`` for ``lambda_j``, so the front's ``c = C z``, ``b = z^H B`` and the
    index is ``||C z|| ||z^H B|| / |Re lambda_j|``. For an output-normal SISO realisation this is
    ``2 |G(-conj(lambda_j))|``.
    """
    n = A.shape[0]
    out = np.empty(n)
    for j in range(n):
        lam = A[j, j]
        z = np.zeros(n, dtype=complex)
        z[j] = 1.0
        if j:
            M = A[:j, :j] - lam * np.eye(j)
            try:
                with np.errstate(all="ignore"):
                    y = scipy.linalg.solve_triangular(M, -A[:j, j], check_finite=False)
            except np.linalg.LinAlgError:
                y = np.full(j, np.nan, dtype=complex)
            if np.all(np.isfinite(y)):
                z[:j] = y
            else:  # a repeated pole: the literal move, whose first Schur vector is z
                Z = np.asfortranarray(np.eye(n, dtype=complex))
                _, Z, _ = ztrexc(np.array(A, dtype=complex, order="F"), Z, j + 1, 1)
                z = Z[:, 0].copy()
        z /= np.linalg.norm(z)
        cz = C @ z
        zb = z.conj() @ B
        out[j] = np.linalg.norm(cz) * np.linalg.norm(zb) / abs(lam.real)
    return out


def _permute(state: _Riding, start: np.ndarray) -> None:
    """Put the poles in the order ``start`` (a permutation of positions) by ``ztrexc`` moves."""
    labels = list(range(state.A.shape[0]))
    for k, want in enumerate(np.asarray(start, dtype=int).tolist()):
        j = labels.index(want)
        state.move(j, k)
        labels.insert(k, labels.pop(j))


def prepare(
    stable: control.StateSpace,
    variant: str = "current",
    *,
    route: str | None = None,
    start: np.ndarray | None = None,
    coordinates: str = "hessenberg",
) -> DppOrdering:
    """Steps 2 and 3 on a stable part, once; :func:`truncate` then gives any order.

    Parameters
    ----------
    stable : control.StateSpace
        The stable part (every pole with negative real part, all observable).
    variant : str
        ``"current"`` (the paper: each index at the pole's current position) or ``"front"``.
    route : str, optional
        Step 2's route (:func:`complex_realisation`).
    start : array of int, optional
        A starting order for Step 3: a permutation of the diagonal positions ``zgees`` returns,
        realised by ``ztrexc`` moves (for measuring how Step 3 depends on it). Default: as
        ``zgees`` returns it.
    coordinates : str
        Where Step 2.1's ``zgees`` runs (:func:`starting_form`): ``"hessenberg"`` (default, the
        controller-Hessenberg form) or ``"given"`` (the stable part as Step 1 returns it; for
        diagnostics).
    """
    if variant not in VARIANTS:
        raise ReductionError(
            f"unknown DPP variant (known: {', '.join(VARIANTS)})", key="variant", value=variant
        )
    T, Bs, Cs, Delta, W = starting_form(stable, coordinates)
    n = T.shape[0]
    A, B, C, route, diagnostics, R = complex_realisation(T, Bs, Cs, route, (Delta, W))
    st = _Riding(A, B, C)
    if start is not None:
        start = np.asarray(start, dtype=int)
        if sorted(start.tolist()) != list(range(n)):
            raise ReductionError("start must be a permutation", key="start", value=start.tolist())
        _permute(st, start)
    start_poles = np.diag(st.A).copy()
    sizes: list[int] = []
    indices: list[float] = []
    poles: list[complex] = []
    pos = 0
    while pos < n:
        if variant == "current":
            ind = st.indices(pos)
        else:
            rows = st.rows(pos)
            ind = front_indices(st.A[pos:, pos:], rows[st.q :].conj().T, rows[: st.q])
        t = pos + int(np.argmax(ind))
        indices.append(float(np.max(ind)))
        lam = complex(st.A[t, t])
        st.move(t, pos)
        pos += 1
        if is_real(lam) or pos == n:
            sizes.append(1)
            poles.append(complex(lam.real, 0.0) if is_real(lam) else lam)
            continue
        rest = np.diag(st.A)[pos:]
        j = pos + int(np.argmin(np.abs(rest - np.conj(lam))))
        st.move(j, pos)
        pos += 1
        sizes.append(2)
        poles.append(complex(lam.real, abs(lam.imag)))
    Bf, Cf = st.BC()
    return DppOrdering(
        A=st.A, B=Bf, C=Cf, sizes=sizes, indices=np.array(indices), poles=np.array(poles),
        T=T, Bs=Bs, Cs=Cs, route=route, variant=variant, start_poles=start_poles,
        diagnostics=diagnostics, R=R, coordinates=coordinates,
    )  # fmt: skip


def _real_part_siso(
    T: np.ndarray, Bs: np.ndarray, Cs: np.ndarray, sizes: list[int], poles: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The real output-normal realisation of the kept units, ``B_r = X_r B_s`` (``dtrsyl``)."""
    Ar, Cr = real_closed_form(sizes, poles)
    if Ar.shape[0] == 0:
        return Ar, np.zeros((0, Bs.shape[1])), Cr
    # A_r^T X + X T = -C_r^T C_s
    X, scale, info = dtrsyl(Ar, T, -(Cr.T @ Cs), trana="T", tranb="N", isgn=1)
    if info < 0:  # pragma: no cover - argument error
        raise RuntimeError(f"dtrsyl argument {-info} is illegal")
    return Ar, (X / scale) @ Bs, Cr


def _real_part_projection(
    T: np.ndarray, Bs: np.ndarray, Cs: np.ndarray, R: np.ndarray, poles: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kept part as the Q-orthogonal projection onto the real invariant subspace of ``poles``.

    ``T`` is reordered (LAPACK ``dtrsen``) to put the blocks of the kept poles first, ``V`` their
    orthonormal real basis; then ``A_r = V^T T V``, ``C_r = C_s V`` and ``B_r`` solves the least
    squares problem ``(R V) B_r = R B_s`` (``Q = R^T R``), i.e. ``B_r = (V^T Q V)^-1 V^T Q B_s``.
    """
    n = T.shape[0]
    select = np.zeros(n, dtype=np.int32)
    lam = _block_poles(T)
    used = np.zeros(len(lam), dtype=bool)
    for z in poles:
        dist = [np.inf if used[k] else abs(p - z) for k, (_i, _s, p) in enumerate(lam)]
        k = int(np.argmin(dist))
        used[k] = True
        i, size, _p = lam[k]
        select[i : i + size] = 1
    Ts, Zs, *_, k, _s, _sep, info = dtrsen(select, np.asfortranarray(T), np.eye(n), job="N")
    if info != 0:  # pragma: no cover - distinct poles always separate
        raise ReductionError("reordering the Schur form failed (dtrsen)", key="order")
    V = Zs[:, :k]
    Br = np.linalg.lstsq(R @ V, R @ Bs, rcond=None)[0]
    return np.array(Ts[:k, :k]), Br, Cs @ V


def _block_poles(T: np.ndarray) -> list[tuple[int, int, complex]]:
    """(start, size, pole with Im >= 0) of each diagonal block of a real Schur form."""
    out = []
    i, n = 0, T.shape[0]
    while i < n:
        if i + 1 < n and T[i + 1, i] != 0.0:
            ev = np.linalg.eigvals(T[i : i + 2, i : i + 2])
            out.append((i, 2, complex(ev[np.argmax(ev.imag)])))
            i += 2
        else:
            out.append((i, 1, complex(T[i, i])))
            i += 1
    return out


def truncate(ordering: DppOrdering, r: int, *, n_unstable: int = 0) -> StableReduction:
    """Step 4: keep the leading ``r`` states of a :func:`prepare`-d stable part, as a real system.

    Raises
    ------
    ReductionError
        ``r`` would split a complex pair (the message names the nearest valid orders), or the
        kept part fails the output-normal breakdown check.
    """
    p, m = ordering.Cs.shape[0], ordering.Bs.shape[1]
    cuts = check_cut(ordering.sizes, r, n_unstable)
    k = cuts.index(r)
    kept = output_normal_residual(ordering.A[:r, :r], ordering.C[:, :r])
    if not kept <= STEP2_RTOL:  # also catches NaN
        raise ReductionError(
            f"DPP's triangular realisation is numerically unreliable for this system: the kept "
            f"part is not output normal (residual ||A + A^H + C^H C|| / ||poles|| = {kept:.1e} > "
            f"{STEP2_RTOL:g}); use another method (e.g. balanced)",
            key="sys",
        )
    if p == 1:
        Ar, Br, Cr = _real_part_siso(
            ordering.T, ordering.Bs, ordering.Cs, ordering.sizes[:k], ordering.poles[:k]
        )
    elif r == 0:
        Ar, Br, Cr = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0))
    else:
        if ordering.R is None:  # pragma: no cover - several outputs always compute R
            raise ReductionError("the Cholesky factor is needed", key="route")
        Ar, Br, Cr = _real_part_projection(
            ordering.T, ordering.Bs, ordering.Cs, ordering.R, ordering.poles[:k]
        )
    diagnostics = dict(ordering.diagnostics)
    diagnostics["kept_residual"] = kept
    return StableReduction(
        Ar, Br, Cr, np.zeros((p, m)), ordering.indices, INDEX_NAME, ordering.poles,
        diagnostics=diagnostics,
    )  # fmt: skip


def truncate_keeping(stable: control.StateSpace, poles: Any, tol: float = 1e-6) -> StableReduction:
    """Steps 2 and 4 with a *given* set of kept poles instead of Step 3's ranking (diagnostics).

    Keeps the poles of the stable part within ``tol * max(1, |pole|)`` of one of ``poles`` (give
    each pair once); the result does not depend on their order (the Gramian is ``I``), so this
    separates Step 3 (which poles) from Steps 2 and 4 (how they are kept).
    """
    T, Bs, Cs = _real_schur(stable)
    p, m = Cs.shape[0], Bs.shape[1]
    wanted = np.atleast_1d(np.asarray(poles, dtype=complex))
    lam = np.linalg.eigvals(T) if T.size else np.zeros(0, dtype=complex)
    units = [z for z in lam if z.imag >= 0 or is_real(z)]
    sizes, kept = [], []
    for z in units:
        if np.any(np.abs(wanted - z) <= tol * max(1.0, abs(z))):
            real = is_real(z)
            sizes.append(1 if real else 2)
            kept.append(complex(z.real, 0.0) if real else z)
    if p != 1:
        return real_truncate_keeping(stable, wanted, tol)
    Ar, Br, Cr = _real_part_siso(T, Bs, Cs, sizes, np.array(kept))
    return StableReduction(Ar, Br, Cr, np.zeros((p, m)), np.zeros(0), INDEX_NAME)


class DPPReductor(Reductor, method="dpp"):
    """The paper's DPP on the stable part: Steps 2 and 3 once, Step 4 per order.

    Options ``start`` and ``coordinates`` (:func:`prepare`).
    """

    option_names = ("start", "coordinates")
    index_name = INDEX_NAME
    pole_based = True
    variant = "current"

    def _prepare(self) -> DppOrdering:
        return prepare(
            self.decomposition.stable,
            self.variant,
            start=self.options.get("start"),
            coordinates=self.options.get("coordinates", "hessenberg"),
        )

    @property
    def ordering(self) -> DppOrdering | None:
        """Steps 2 and 3 (None when the stable part is empty)."""
        return self._cached()

    def _indices(self) -> np.ndarray:
        return np.asarray(self._cached().indices, dtype=float)

    def _truncate(self, r: int) -> StableReduction:
        return truncate(self._cached(), r, n_unstable=self.n_unstable)


class DPPFrontReductor(DPPReductor, method="dpp-front"):
    """``dpp-front``: :class:`DPPReductor` with each index evaluated as if moved to the front."""

    variant = "front"
