"""Multiple shooting solved exactly: Levenberg-Marquardt with the window states eliminated.

The unknowns are the fit's parameters ``p`` (a few, with box bounds) and every window's initial
state ``z_w`` (three per window, free). A window's residual depends on ``p`` and on its own
``z_w`` only, so the Gauss-Newton normal equations are block-arrowhead: a 3 x 3 block per
window and a dense block for ``p``. Eliminating the window blocks (the Schur complement, as in
bundle adjustment) leaves a system of the size of ``p``; the states' steps follow window by
window. Each iteration needs one Jacobian (one batched rollout of every window, its three state
perturbations and one per dynamic parameter) and one trial rollout; the damping is
Marquardt's, scaled by the Jacobian's column norms. A parameter at a bound whose step points out
of the box is held for that step (an active set).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["Solution", "solve"]

Residual = Callable[[np.ndarray, np.ndarray], np.ndarray]
Jacobian = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass
class Solution:
    """The optimum: parameters ``p``, window states ``z`` (windows x 3), residual ``r``
    (windows x residuals), its Jacobians ``jp`` (windows x residuals x parameters) and ``jz``
    (windows x residuals x 3) at the last accepted point, the cost ``sum r^2`` and the
    iterations done."""

    p: np.ndarray
    z: np.ndarray
    r: np.ndarray
    jp: np.ndarray
    jz: np.ndarray
    cost: float
    iterations: int


def _step(
    r: np.ndarray,
    jp: np.ndarray,
    jz: np.ndarray,
    damping: float,
    held: np.ndarray,
    held_dp: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The damped Gauss-Newton step (dp, dz) with the parameters ``held`` moved by
    ``held_dp`` (to a bound, or not at all)."""
    dz_scale = np.einsum("wrk,wrk->wk", jz, jz) + 1e-300
    dp_scale = np.einsum("wrp,wrp->p", jp, jp) + 1e-300
    u = np.einsum("wrk,wrl->wkl", jz, jz) + damping * dz_scale[:, :, None] * np.eye(3)
    w = np.einsum("wrk,wrp->wkp", jz, jp)
    gz = np.einsum("wrk,wr->wk", jz, r)
    gp = np.einsum("wrp,wr->p", jp, r)
    v = np.einsum("wrp,wrq->pq", jp, jp) + damping * np.diag(dp_scale)
    u_inv_w = np.linalg.solve(u, w)
    u_inv_g = np.linalg.solve(u, gz[:, :, None])[:, :, 0]
    schur = v - np.einsum("wkp,wkq->pq", w, u_inv_w)
    rhs = -gp + np.einsum("wkp,wk->p", w, u_inv_g)
    free = ~held
    dp = np.where(held, held_dp, 0.0)
    if free.any():
        sub = schur[np.ix_(free, free)]
        rest = rhs[free] - schur[np.ix_(free, held)] @ dp[held]
        dp[free] = np.linalg.lstsq(sub, rest, rcond=1e-12)[0]
    dz = -(u_inv_g + np.einsum("wkp,p->wk", u_inv_w, dp))
    return dp, dz


def _held(p: np.ndarray, dp: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The parameters at a bound whose step points out of the box."""
    span = np.maximum(hi - lo, 1e-300)
    at_lo = (p - lo <= 1e-12 * span) & (dp < 0)
    at_hi = (hi - p <= 1e-12 * span) & (dp > 0)
    return at_lo | at_hi


def solve(
    residual: Residual,
    jacobian: Jacobian,
    p0: np.ndarray,
    z0: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    iterations: int,
    tolerance: float = 1e-6,
    progress: Callable[[int, float], None] | None = None,
) -> Solution:
    """Minimise ``sum residual(p, z)^2`` over the parameters ``p`` (within ``bounds``) and the
    window states ``z`` (module docstring).

    Parameters
    ----------
    residual : callable
        ``(p, z) -> r``, windows x residuals.
    jacobian : callable
        ``(p, z) -> (r, dr/dp, dr/dz)`` with shapes (windows x residuals), (windows x residuals
        x parameters), (windows x residuals x 3).
    p0, z0 : ndarray
        The starting point (``p0`` inside the bounds).
    bounds : tuple of ndarray
        Lower and upper bounds of ``p``.
    iterations : int
        At most this many Jacobians (each followed by trials until one lowers the cost).
    tolerance : float
        Stop when an accepted step lowers the cost by less than this fraction.
    progress : callable, optional
        Called with the iteration and the cost after every accepted step.
    """
    lo, hi = (np.asarray(b, dtype=float) for b in bounds)
    p, z = np.clip(np.asarray(p0, dtype=float), lo, hi), np.asarray(z0, dtype=float)
    r, jp, jz = jacobian(p, z)
    cost, damping, done = float(np.sum(r * r)), 1e-4, 0
    while done < iterations:
        done += 1
        improved = False
        for _ in range(12):  # raise the damping until a trial lowers the cost
            held = np.zeros(p.size, dtype=bool)
            dp, dz = _step(r, jp, jz, damping, held, np.zeros(p.size))
            for _ in range(p.size):  # hold what leaves the box at its bound, solve the rest
                out = _held(p, dp, lo, hi) | (p + dp < lo) | (p + dp > hi)
                if not (out & ~held).any():
                    break
                held |= out
                dp, dz = _step(r, jp, jz, damping, held, np.clip(p + dp, lo, hi) - p)
            trial_p = np.clip(p + dp, lo, hi)
            trial_r = residual(trial_p, z + dz)
            trial = float(np.sum(trial_r * trial_r))
            if trial < cost:
                improved = True
                break
            damping *= 8.0
        if not improved:
            break
        gain = (cost - trial) / cost
        p, z, cost = trial_p, z + dz, trial
        damping = max(damping / 4.0, 1e-9)
        r, jp, jz = jacobian(p, z)
        if progress is not None:
            progress(done, cost)
        if gain < tolerance:
            break
    return Solution(p, z, r, jp, jz, float(np.sum(r * r)), done)
