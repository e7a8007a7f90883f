"""``method="dpp-real"``: this project's real-arithmetic variant of DPP, not the paper's algorithm.

The paper's Step 2.1 is the *complex* Schur form (see :mod:`sbtwb_sim.reduction.dpp`): every pole
of a complex pair has its own diagonal position and its own index. This variant works on the
*real* Schur form instead, where a pair is one 2x2 block with one index (the 2-norm of the 2x2
product ``c_i b_i``). It was this project's first reading of Section V.B and is kept, as a named
variant, for comparison.

Step 2, the triangular realisation: ``A_s = U Delta U^T`` (real Schur form); the upper-triangular
Cholesky factor ``R`` of the observability Gramian ``Q = R^T R`` of ``(Delta, C U)`` is computed
*directly* by Hammarling's method (SLICOT SB03OD through slycot, on the Schur form), never by
forming ``Q`` and factoring it (that fails on eq. (7), whose -0.2023 mode nearly cancels); then
``T = U R^-1`` gives ``(R Delta R^-1, R U^T B, C U R^-1)``: still upper quasi-triangular, with
observability Gramian ``I``.

Step 3, greedy reordering: each pole (a complex pair counts once) has the H-infinity dominance
index ``||c_i b_i||_2 / |Re lambda_i|`` (``c_i`` its column(s) of ``C``, ``b_i`` its row(s) of
``B``). The largest one of the trailing, not yet ordered realisation is moved to its front by
orthogonal swaps (LAPACK ``dtrexc``, a complex pair moving as one 2x2 block), and the procedure
repeats on the rest. Moving a block over a distance ``d`` costs O(n d) for ``A`` plus O((p + q) d)
for ``B`` and ``C`` (the rows of ``C`` and of ``B^T`` ride along as ``dtrexc``'s "Q" matrix), and
only the indices of the ``d`` passed-over positions change; so a step costs O(n d) + O(n), never a
full-matrix operation. The swaps are orthogonal, so the Gramian stays ``I``.

Step 4: truncation to the leading ``r`` states (their poles are a subset of the original ones).
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dtrexc, dtrsen

from ..errors import ReductionError
from .base import Reductor
from .checks import check_cut
from .gramians import observability_factor, unobservable_error
from .result import StableReduction
from .triangular import block_pole, block_sizes, ensure_schur, standardise_blocks

__all__ = [
    "INDEX_NAME",
    "STEP2_RTOL",
    "DPPRealReductor",
    "block_indices",
    "dpp_order",
    "output_normal_residual",
    "triangular_realisation",
    "truncate_keeping",
]

INDEX_NAME = "H-infinity dominance index"

#: Largest accepted output-normal residual of the part DPP returns (see
#: :func:`output_normal_residual`): a breakdown check, not an accuracy target (the residuals
#: found on sound and on broken realisations: bench/README.md). The residual of the whole
#: realisation is reported (``diagnostics["step2_residual"]``) but not judged: weakly observable
#: trailing poles may be inaccurate without touching what is kept.
STEP2_RTOL = 1e-6


def triangular_realisation(stable: control.StateSpace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 2: ``(R Delta R^-1, R U^T B, C U R^-1)`` with the Gramian's Cholesky factor ``R``.

    Parameters
    ----------
    stable : control.StateSpace
        A stable system (every pole with negative real part) whose modes are all observable.

    Returns
    -------
    A, B, C : ndarray
        Upper quasi-triangular ``A`` in standard real Schur form (Fortran order), ``B``, ``C``;
        the observability Gramian of ``(A, C)`` is the identity.

    Raises
    ------
    ReductionError
        The Cholesky factor has a zero pivot: a mode of the stable part is unobservable.
    """
    A0, B0, C0 = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
    n = A0.shape[0]
    Delta, U = ensure_schur(A0)
    Bs, Cs = U.T @ B0, C0 @ U
    # SB03OD: Delta^T Q + Q Delta = -Cs^T Cs, Q = R^T R, on the Schur form (fact = 'F').
    R = observability_factor(Delta, Cs)
    # The Gramian of a large system is numerically singular (its eigenvalues decay fast), so R is
    # very ill-conditioned, yet the output-normal realisation below is well scaled (||A||, ||C||
    # moderate) and the triangular solves are accurate; only an exactly zero pivot is fatal.
    if np.any(np.diag(R) == 0.0):
        raise unobservable_error()
    # A = R Delta R^-1  <=>  R^T A^T = (R Delta)^T
    At = scipy.linalg.solve_triangular(R, (R @ Delta).T, trans="T", lower=False).T
    # the product of (quasi-)triangular factors has Delta's block structure; clear round-off
    structure = np.triu(np.ones((n, n), dtype=bool), -1)
    sub = np.zeros(n - 1 if n else 0, dtype=bool)
    if n > 1:
        sub = np.diag(Delta, -1) != 0.0
    structure[np.arange(1, n), np.arange(n - 1)] = sub
    At = np.where(structure, At, 0.0)
    Bt = R @ Bs
    Ct = scipy.linalg.solve_triangular(R, Cs.T, trans="T", lower=False).T
    if not (np.all(np.isfinite(At)) and np.all(np.isfinite(Ct))):
        raise unobservable_error()
    At = np.asfortranarray(At)
    standardise_blocks(At, Bt, Ct)
    return At, Bt, Ct


def output_normal_residual(A: np.ndarray, C: np.ndarray) -> float:
    """``||A + A^T + C^T C||_F / ||blockdiag(A)||_F``: how far ``(A, C)`` is from output normal.

    In exact arithmetic the triangular realisation (and every leading part of it) has
    observability Gramian ``I``, so ``A + A^T + C^T C = 0``, and its entries are bounded by the
    poles (``|a_ij| <= 2 max|Re lambda|``); the scale is the norm of the diagonal blocks, which
    hold the poles. Computed through ``R^-1`` with an ill-conditioned ``R`` the identity fails by
    orders of magnitude where the Gramian is numerically singular: the residual detects that
    breakdown (the values found on the MOR benchmarks: bench/README.md).
    """
    n = A.shape[0]
    if n == 0:
        return 0.0
    band = np.triu(np.tril(A, 1), -1)
    # keep only the diagonal blocks: 2x2 blocks have a non-zero subdiagonal entry
    sub = np.diag(A, -1) != 0.0
    sup_keep = np.zeros(n - 1, dtype=bool)
    sup_keep[sub] = True
    band[np.arange(n - 1), np.arange(1, n)] *= sup_keep
    scale = float(np.linalg.norm(band))
    if scale == 0.0:
        return 0.0
    return float(np.linalg.norm(A + A.T + C.T @ C)) / scale


def block_indices(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, starts: np.ndarray, sizes: np.ndarray
) -> np.ndarray:
    """``||c_i b_i||_2 / |Re lambda_i|`` of the blocks at rows ``starts`` (sizes 1, 2), vectorised.

    For a 1x1 block ``c_i b_i`` has rank one, so its 2-norm is ``||c_i|| ||b_i||``; for a 2x2
    block it is the square root of the larger eigenvalue of the 2x2 product
    ``(c_i^T c_i)(b_i b_i^T)``.
    """
    starts = np.asarray(starts, dtype=int)
    sizes = np.asarray(sizes, dtype=int)
    out = np.empty(starts.size)
    one = sizes == 1
    if np.any(one):
        i = starts[one]
        norm = np.linalg.norm(C[:, i], axis=0) * np.linalg.norm(B[i, :], axis=1)
        out[one] = norm / np.abs(A[i, i])
    if np.any(~one):
        i = starts[~one]
        c0, c1 = C[:, i], C[:, i + 1]  # q x k
        b0, b1 = B[i, :], B[i + 1, :]  # k x p
        g1 = np.stack(
            [[np.sum(c0 * c0, 0), np.sum(c0 * c1, 0)], [np.sum(c1 * c0, 0), np.sum(c1 * c1, 0)]]
        )
        g2 = np.stack(
            [[np.sum(b0 * b0, 1), np.sum(b0 * b1, 1)], [np.sum(b1 * b0, 1), np.sum(b1 * b1, 1)]]
        )
        prod = np.einsum("ijk,jlk->ilk", g1, g2)  # 2 x 2 x k
        half_tr = 0.5 * (prod[0, 0] + prod[1, 1])
        det = prod[0, 0] * prod[1, 1] - prod[0, 1] * prod[1, 0]
        lam = half_tr + np.sqrt(np.maximum(half_tr**2 - det, 0.0))
        re = 0.5 * (A[i, i] + A[i + 1, i + 1])
        out[~one] = np.sqrt(np.maximum(lam, 0.0)) / np.abs(re)
    return out


class _Rows:
    """The rows of ``C`` and ``B^T`` riding along ``dtrexc``'s "Q" (post-multiplied by the swaps'
    ``Z``); for a tiny ``n`` with many channels, ``Z`` is accumulated and applied on demand."""

    def __init__(self, B: np.ndarray, C: np.ndarray, n: int) -> None:
        self.q, self.h = C.shape[0], C.shape[0] + B.shape[1]
        self.ride = self.h <= n
        if self.ride:
            self.M = np.zeros((n, n), order="F")
            self.M[: self.q] = C
            self.M[self.q : self.h] = B.T
        else:
            self.M = np.asfortranarray(np.eye(n))
            self.W0 = np.vstack([C, B.T])

    def columns(self, lo: int | None = None, hi: int | None = None) -> np.ndarray:
        """The ``h`` rows of ``[C; B^T]`` in columns ``lo:hi``."""
        if self.ride:
            return self.M[: self.h, lo:hi]
        return self.W0 @ self.M[:, lo:hi]

    def indices(self, A: np.ndarray, lo: int, sizes: list[int]) -> list[float]:
        """Indices of consecutive blocks of the given sizes starting at row ``lo``."""
        if not sizes:
            return []
        starts = lo + np.cumsum([0, *sizes[:-1]])
        hi = lo + sum(sizes)
        rows = self.columns(lo, hi)
        return block_indices(
            A[lo:hi, lo:hi], rows[self.q :].T, rows[: self.q], starts - lo, np.array(sizes)
        ).tolist()


def dpp_order(
    A: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int], np.ndarray, np.ndarray]:
    """Step 3: greedy reordering by the H-infinity dominance index.

    Parameters
    ----------
    A, B, C : ndarray
        The triangular realisation of :func:`triangular_realisation` (not modified).

    Returns
    -------
    A, B, C : ndarray
        The reordered realisation: blocks in decreasing order of their index at selection.
    sizes : list of int
        The block sizes (1 or 2) in the new order.
    indices : ndarray
        The index of each block when it was selected (the value compared in step 3.2).
    poles : ndarray
        The pole of each block (a complex pair once, Im > 0).
    """
    A = np.array(A, dtype=float, order="F")
    rows = _Rows(B, C, A.shape[0])
    rem_sizes = block_sizes(A)
    rem_index = rows.indices(A, 0, rem_sizes)
    out_sizes: list[int] = []
    out_index: list[float] = []
    out_poles: list[complex] = []
    pos = 0
    while rem_sizes:
        t = int(np.argmax(rem_index))
        ifst = pos + sum(rem_sizes[:t])
        size = rem_sizes[t]
        out_index.append(rem_index[t])
        if t > 0:
            A, rows.M, info = dtrexc(A, rows.M, ifst + 1, pos + 1, overwrite_a=1, overwrite_q=1)
            if info != 0:
                raise ReductionError(
                    "reordering the Schur form failed (dtrexc: two poles too close to swap "
                    f"stably, near {block_pole(A, pos, size):.6g})",
                    key="sys",
                )
            # only the blocks passed over changed (position and content): rescan and re-index
            moved = block_sizes(A, pos, ifst + size)
            size, passed = moved[0], moved[1:]
            rem_sizes = passed + rem_sizes[t + 1 :]
            rem_index = rows.indices(A, pos + size, passed) + rem_index[t + 1 :]
        else:
            rem_sizes = rem_sizes[1:]
            rem_index = rem_index[1:]
        out_sizes.append(size)
        out_poles.append(block_pole(A, pos, size))
        pos += size
    final = rows.columns()
    q = rows.q
    return (
        A,
        final[q:].T.copy(),
        final[:q].copy(),
        out_sizes,
        np.array(out_index),
        np.array(out_poles),
    )


def prepare(stable: control.StateSpace) -> tuple[np.ndarray, ...]:
    """Steps 2 and 3 once: the reordered ``(A, B, C)``, block sizes, indices and poles."""
    A, B, C = triangular_realisation(stable)
    return dpp_order(A, B, C)


def truncate(prepared: tuple[np.ndarray, ...], r: int, *, n_unstable: int = 0) -> StableReduction:
    """Step 4 on a :func:`prepare`-d stable part (breakdown check included)."""
    A, B, C, sizes, indices, poles = prepared
    p, m = C.shape[0], B.shape[1]
    check_cut(list(sizes), r, n_unstable)
    whole = output_normal_residual(A, C)
    kept = output_normal_residual(A[:r, :r], C[:, :r])
    if not kept <= STEP2_RTOL:  # also catches NaN
        raise ReductionError(
            f"DPP's triangular realisation T = U R^-1 is numerically unreliable for this system: "
            f"the kept part is not output normal (residual ||A + A^T + C^T C|| / ||poles|| = "
            f"{kept:.1e} > {STEP2_RTOL:g}; whole realisation {whole:.1e}), because the "
            "observability Gramian is too close to singular for step 2 in double precision; use "
            "another method (e.g. balanced or dpp)",
            key="sys",
        )
    return StableReduction(
        np.array(A[:r, :r]),
        B[:r].copy(),
        C[:, :r].copy(),
        np.zeros((p, m)),
        indices,
        INDEX_NAME,
        poles,
        diagnostics={"step2_residual": whole, "kept_residual": kept},
    )


def truncate_keeping(
    stable: control.StateSpace, poles: np.ndarray, tol: float = 1e-6
) -> StableReduction:
    """Steps 2 and 4 with a *given* set of kept poles instead of step 3's ranking (diagnostics).

    The triangular realisation is reordered (LAPACK ``dtrsen``, orthogonal, so the Gramian stays
    ``I``) to put the blocks whose pole lies within ``tol * max(1, |pole|)`` of one of ``poles``
    (give each complex pair once) first, and truncated there. Since the observability Gramian is
    ``I``, the result is the same whatever order the kept poles have among themselves, so this
    separates step 3 (which poles) from steps 2 and 4 (how they are kept).
    """
    p, m = stable.noutputs, stable.ninputs
    A, B, C = triangular_realisation(stable)
    n = A.shape[0]
    wanted = np.atleast_1d(np.asarray(poles, dtype=complex))
    select = np.zeros(n, dtype=np.int32)
    i = 0
    for z in block_sizes(A):
        lam = block_pole(A, i, z)
        if np.any(np.abs(wanted - lam) <= tol * max(1.0, abs(lam))):
            select[i : i + z] = 1
        i += z
    T, Z, *_, k, _s, _sep, info = dtrsen(select, A, np.eye(n), job="N")
    if info != 0:
        raise ReductionError("reordering the Schur form failed (dtrsen)", key="poles")
    Bt, Ct = Z.T @ B, C @ Z
    return StableReduction(
        np.array(T[:k, :k]), Bt[:k], Ct[:, :k], np.zeros((p, m)), np.zeros(0), INDEX_NAME
    )


class DPPRealReductor(Reductor, method="dpp-real"):
    """``dpp-real`` on the stable part: Steps 2 and 3 once (:func:`prepare`), Step 4 per order."""

    index_name = INDEX_NAME
    pole_based = True

    def _prepare(self) -> tuple[np.ndarray, ...]:
        return prepare(self.decomposition.stable)

    @property
    def ordering(self) -> tuple[np.ndarray, ...] | None:
        """The reordered realisation, block sizes, indices and poles (None if nothing is stable)."""
        return self._cached()

    def _indices(self) -> np.ndarray:
        return np.asarray(self._cached()[4], dtype=float)

    def _truncate(self, r: int) -> StableReduction:
        return truncate(self._cached(), r, n_unstable=self.n_unstable)
