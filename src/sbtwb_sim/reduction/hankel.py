"""Optimal Hankel-norm approximation by Glover's method, on the stable part.

K. Glover, "All optimal Hankel-norm approximations of linear multivariable systems and their
L-infinity error bounds", IJC 39(6), 1984 (Theorem 6.3; also Zhou, Doyle and Glover, *Robust and
Optimal Control*, Section 8.4). SLICOT's AB09ED is not wrapped by slycot, so it is implemented here:

1. a balanced realisation of the stable part, minimal to SLICOT's tolerance (AB09AD, square-root
   method, at full order), with Hankel singular values ``sigma_1 >= ... >= sigma_n``;
2. ``sigma = sigma_{r+1}`` with its multiplicity ``mu`` (the singular values within a relative
   ``1e-8`` of it), permuted to the end: ``Sigma = diag(Sigma_1, sigma I_mu)``;
3. the all-pass dilation ``B_2 = -C_2^T U`` (``U = -pinv(C_2^T) B_2``), ``Gamma = Sigma_1^2 -
   sigma^2 I``, ``A^ = Gamma^-1 (sigma^2 A11^T + Sigma_1 A11 Sigma_1 - sigma C1^T U B1^T)``,
   ``B^ = Gamma^-1 (Sigma_1 B1 + sigma C1^T U)``, ``C^ = C1 Sigma_1 + sigma U B1^T``;
   ``A^`` has exactly ``r`` stable and ``n - r - mu`` anti-stable eigenvalues;
4. the stable part of ``(A^, B^, C^)`` (ordered Schur form and a Sylvester equation) is the
   optimal Hankel-norm approximation; the anti-stable part is discarded.

The D term: the Hankel norm does not see ``D``, so it is a choice. This module keeps the
original ``D`` (the reduced stable part is strictly proper and nothing is added), as the other
truncation methods do, so high-frequency gain is preserved. Glover's ``D^ = D - sigma U`` is the
choice that makes the dilation error ``sigma`` times an all-pass; it is not used.

:class:`HankelReductor` computes step 1 once; steps 2 to 4 depend on the order.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..errors import ReductionError
from .balanced import balanced_realisation
from .base import HankelSingularValueReductor
from .decomposition import block_diagonalise
from .result import StableReduction

__all__ = ["INDEX_NAME", "MULTIPLICITY_RTOL", "HankelReductor"]

INDEX_NAME = "hankel singular values"
MULTIPLICITY_RTOL = 1e-8
"""Hankel singular values within this relative distance of ``sigma_{r+1}`` count as equal to it."""


class HankelReductor(HankelSingularValueReductor, method="hankel"):
    """Glover's optimal Hankel-norm approximation of the stable part (module docstring)."""

    def _prepare(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return balanced_realisation(self.decomposition.stable)

    def _hsv(self) -> np.ndarray:
        return self._cached()[4]

    def _truncate(self, r: int) -> StableReduction:
        """The approximation of degree ``r``.

        Raises
        ------
        ReductionError
            ``sigma_r = sigma_{r+1}`` (no optimal approximation of degree exactly ``r``), or
            ``r`` above the numerically minimal order.
        """
        nmin, Ab, Bb, Cb, hsv = self._cached()
        p, m = Cb.shape[0], Bb.shape[1]
        zero_d = np.zeros((p, m))
        n_unstable = self.n_unstable
        if r > nmin:
            raise ReductionError(
                f"the stable part has only {nmin} Hankel singular values above SLICOT's tolerance; "
                f"the largest attainable order is {nmin + n_unstable}",
                key="order",
                value=r + n_unstable,
            )
        if r == nmin:
            return StableReduction(Ab.copy(), Bb.copy(), Cb.copy(), zero_d, hsv, INDEX_NAME)
        if r == 0:
            return StableReduction(
                np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), zero_d, hsv, INDEX_NAME
            )
        sig = hsv[:nmin]
        sigma = sig[r]
        same = np.abs(sig - sigma) <= MULTIPLICITY_RTOL * sigma
        if same[r - 1]:
            first = int(np.argmax(same))
            last = int(np.nonzero(same)[0][-1]) + 1
            raise ReductionError(
                f"sigma_{r} = sigma_{r + 1} = {sigma:.6g}: no optimal Hankel-norm approximation "
                f"of degree exactly {r}; valid orders nearby: {first + n_unstable} or "
                f"{last + n_unstable}",
                key="order",
                value=r + n_unstable,
            )
        keep = np.nonzero(~same)[0]
        grp = np.nonzero(same)[0]
        Sigma1 = sig[keep]
        A11 = Ab[np.ix_(keep, keep)]
        B1, B2 = Bb[keep], Bb[grp]
        C1, C2 = Cb[:, keep], Cb[:, grp]
        U = -np.linalg.pinv(C2.T) @ B2  # p x m, B2 = -C2^T U
        gamma = Sigma1**2 - sigma**2
        Ah = (
            sigma**2 * A11.T + Sigma1[:, None] * A11 * Sigma1[None, :] - sigma * C1.T @ U @ B1.T
        ) / gamma[:, None]
        Bh = (Sigma1[:, None] * B1 + sigma * C1.T @ U) / gamma[:, None]
        Ch = C1 * Sigma1[None, :] + sigma * U @ B1.T
        T, Z, k = scipy.linalg.schur(Ah, output="real", sort=lambda re, im: re < 0.0)
        if k != r:
            raise ReductionError(
                f"the all-pass dilation has {k} stable poles instead of {r} (numerically "
                "ill-conditioned Hankel singular values); choose another order",
                key="order",
                value=r + n_unstable,
            )
        (Ar, Br, Cr), _, _ = block_diagonalise(T, Z, Bh, Ch, int(k))
        return StableReduction(Ar, Br, Cr, zero_d, hsv, INDEX_NAME)
