"""Modal truncation by the classical residue dominance ``||R_i||_2 / |Re lambda_i|``.

``G_s(s) = sum_i R_i / (s - lambda_i)`` with ``R_i = (C v_i)(w_i^H B) / (w_i^H v_i)`` (right and
left eigenvectors; simple poles assumed: a defective pole has an ill-conditioned residue). A
complex pair shares one index (listed once, Im > 0). The most dominant poles are kept: the Schur
form is reordered to put them first (LAPACK ``dtrsen``) and the kept part is decoupled by a
Sylvester equation, so the result is exactly the sum of the kept modal terms, and real.
:class:`ModalReductor` computes the Schur form and the indices once; each order is then one
reordering and one Sylvester equation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dtrsen

from ..errors import ReductionError
from .base import Reductor
from .checks import check_cut
from .decomposition import block_diagonalise
from .result import StableReduction
from .triangular import block_pole, block_sizes, ensure_schur

__all__ = ["INDEX_NAME", "ModalReductor", "residue_indices"]

INDEX_NAME = "residue dominance index"


def residue_indices(
    T: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[list[int], np.ndarray, np.ndarray]:
    """Residue dominance index of each diagonal block of the real Schur form ``T``.

    Returns
    -------
    sizes : list of int
        Block sizes in diagonal order.
    poles : ndarray
        One pole per block (Im >= 0).
    indices : ndarray
        ``||R_i||_2 / |Re lambda_i|`` per block.
    """
    lam, W, V = scipy.linalg.eig(T, left=True, right=True)
    sizes = block_sizes(T)
    poles, indices = [], []
    used = np.zeros(lam.size, dtype=bool)
    i = 0
    for z in sizes:
        pole = block_pole(T, i, z)
        dist = np.where(used, np.inf, np.abs(lam - pole))
        k = int(np.argmin(dist))
        used[k] = True
        if z == 2:  # also consume the conjugate
            dist = np.where(used, np.inf, np.abs(lam - np.conj(pole)))
            used[int(np.argmin(dist))] = True
        v, w = V[:, k], W[:, k]
        residue = np.outer(C @ v, w.conj() @ B) / (w.conj() @ v)
        poles.append(pole)
        indices.append(float(np.linalg.norm(residue, 2)) / abs(pole.real))
        i += z
    return sizes, np.array(poles), np.array(indices)


class ModalReductor(Reductor, method="modal"):
    """Modal truncation of the stable part by residue dominance (module docstring)."""

    index_name = INDEX_NAME
    pole_based = True

    def _prepare(self) -> dict[str, Any]:
        A0, B0, C0 = (np.asarray(getattr(self.decomposition.stable, k), dtype=float) for k in "ABC")
        T, U = ensure_schur(A0)
        Bs, Cs = U.T @ B0, C0 @ U
        sizes, poles, indices = residue_indices(T, Bs, Cs)
        order = np.argsort(-indices, kind="stable")
        return {
            "T": T, "Bs": Bs, "Cs": Cs, "sizes": sizes, "order": order,
            "ranked_sizes": [sizes[k] for k in order],
            "indices": indices[order], "poles": poles[order],
        }  # fmt: skip

    def _indices(self) -> np.ndarray:
        return self._cached()["indices"]

    def _truncate(self, r: int) -> StableReduction:
        """Keep the ``r`` states of the most residue-dominant poles.

        Raises
        ------
        ReductionError
            ``r`` would split a complex pair (the message names the nearest valid orders).
        """
        cache = self._cached()
        T, sizes, order = cache["T"], cache["sizes"], cache["order"]
        n = T.shape[0]
        p, m = cache["Cs"].shape[0], cache["Bs"].shape[1]
        cuts = check_cut(cache["ranked_sizes"], r, self.n_unstable)
        kept_blocks = set(order[: cuts.index(r)].tolist())
        select = np.zeros(n, dtype=np.int32)
        i = 0
        for b, z in enumerate(sizes):
            if b in kept_blocks:
                select[i : i + z] = 1
            i += z
        Ts, Zs, *_, mk, _s, _sep, info = dtrsen(select, np.asfortranarray(T), np.eye(n), job="N")
        if info != 0 or mk != r:
            raise ReductionError(
                "reordering the Schur form failed (dtrsen: poles too close to separate)",
                key="order",
                value=r + self.n_unstable,
            )
        (Ar, Br, Cr), _, _ = block_diagonalise(Ts, Zs, cache["Bs"], cache["Cs"], r)
        return StableReduction(
            Ar, Br, Cr, np.zeros((p, m)), cache["indices"], INDEX_NAME, cache["poles"]
        )
