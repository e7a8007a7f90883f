"""Balanced truncation (SLICOT AB09AD) and singular perturbation approximation (AB09ND).

Both run on the stable part only, as MATLAB's ``balancmr``/``balred`` do for unstable systems.
``job="B"`` is the square-root method (a balanced reduced realisation), ``job="N"`` the
balancing-free square-root method (Varga): same transfer function, better-conditioned
realisation. Either exposes the Hankel singular values of the stable part.
"""

from __future__ import annotations

from typing import Any

import control
import numpy as np
import slycot

from ..errors import ReductionError
from .result import StableReduction

__all__ = ["INDEX_NAME", "reduce_balanced", "reduce_spa"]

INDEX_NAME = "hankel singular values"


def _check_flags(job: Any, equil: Any) -> tuple[str, str]:
    if job not in ("B", "N"):
        raise ReductionError(
            "job must be 'B' (square root) or 'N' (balancing-free)", key="job", value=job
        )
    if equil not in ("N", "S"):
        raise ReductionError(
            "equil must be 'N' (no scaling) or 'S' (scale first)", key="equil", value=equil
        )
    return job, equil


def _check_order_reached(nr: int, r: int, hsv: np.ndarray, n_unstable: int) -> None:
    if nr < r:
        raise ReductionError(
            f"the stable part has only {nr} Hankel singular values above SLICOT's tolerance "
            f"(the rest, down to {float(hsv[-1]):.3g}, belong to numerically non-minimal modes); "
            f"the largest attainable order is {nr + n_unstable}",
            key="order",
            value=r + n_unstable,
        )


def reduce_balanced(
    stable: control.StateSpace, r: int, *, n_unstable: int = 0, job: str = "B", equil: str = "N"
) -> StableReduction:
    """Balanced truncation of a stable part to ``r`` states (SLICOT AB09AD).

    Parameters
    ----------
    stable : control.StateSpace
        Stable, strictly proper.
    r : int
        Order to keep.
    n_unstable : int, optional
        Only for error messages (valid total orders).
    job, equil : str, optional
        AB09AD's JOB (``"B"`` square root, ``"N"`` balancing-free) and EQUIL (``"N"``, ``"S"``).
    """
    job, equil = _check_flags(job, equil)
    n, m, p = stable.nstates, stable.ninputs, stable.noutputs
    if n == 0:
        return StableReduction.empty(stable, INDEX_NAME)
    A, B, C = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
    nr, Ar, Br, Cr, hsv = slycot.ab09ad(
        "C", job, equil, n, m, p, A.copy(), B.copy(), C.copy(), nr=r, tol=0.0
    )
    _check_order_reached(int(nr), r, hsv, n_unstable)
    return StableReduction(
        np.array(Ar[:nr, :nr]), np.array(Br[:nr, :m]), np.array(Cr[:p, :nr]), np.zeros((p, m)),
        np.asarray(hsv, dtype=float), INDEX_NAME,
    )  # fmt: skip


def reduce_spa(
    stable: control.StateSpace, r: int, *, n_unstable: int = 0, job: str = "B", equil: str = "N"
) -> StableReduction:
    """Singular perturbation approximation of a stable part to ``r`` states (SLICOT AB09ND).

    The DC gain of the stable part is kept, so the feedthrough changes: the returned ``D`` is
    the feedthrough the method *adds*.
    """
    job, equil = _check_flags(job, equil)
    n, m, p = stable.nstates, stable.ninputs, stable.noutputs
    if n == 0:
        return StableReduction.empty(stable, INDEX_NAME)
    A, B, C = (np.asarray(getattr(stable, k), dtype=float) for k in "ABC")
    D = np.zeros((p, m))
    nr, Ar, Br, Cr, Dr, _ns, hsv = slycot.ab09nd(
        "C",
        job,
        equil,
        n,
        m,
        p,
        A.copy(),
        B.copy(),
        C.copy(),
        D,
        alpha=0.0,
        nr=r,
        tol1=0.0,
        tol2=0.0,
    )
    _check_order_reached(int(nr), r, hsv, n_unstable)
    return StableReduction(
        np.array(Ar[:nr, :nr]), np.array(Br[:nr, :m]), np.array(Cr[:p, :nr]), np.array(Dr[:p, :m]),
        np.asarray(hsv, dtype=float), INDEX_NAME,
    )  # fmt: skip
