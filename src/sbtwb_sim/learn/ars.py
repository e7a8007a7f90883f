"""Augmented Random Search (Mania, Guy and Recht 2018) of a linear policy on the vector env.

The policy is ``a = clip(M (y / s), -1, 1)`` with ``y`` the measured tilt, tilt rate and
flywheel speed (the observation's first three entries), ``s`` the spec's scales and ``M`` a
1 x 3 gain, starting from zero. One iteration (ARS V1-t, the basic random search with the top
``b`` directions and the returns' standard deviation):

1. draw ``N`` directions ``delta_k`` (standard normal, 1 x 3);
2. roll out ``M + nu delta_k`` and ``M - nu delta_k`` on the same ``episodes`` initial states
   (one batched vector environment of ``(2 N + 1) episodes`` bicycles; the last ``episodes``
   rows run ``M`` itself, for the learning curve), each return the sum of rewards up to the
   episode's end, averaged over the episodes;
3. keep the ``b`` directions with the largest ``max(r+, r-)``, and step
   ``M += alpha / (b sigma_R) sum (r+_k - r-_k) delta_k`` with ``sigma_R`` the standard
   deviation of those ``2 b`` returns.

The learned controller is the static gain ``U = supply_v M / s . y`` [V] from (tilt, tilt_rate,
wheel_speed): the loop clips it to the supply as the environment clips the action.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
from gymnasium.vector import AutoresetMode

from ..envs.vector import BalanceVectorEnv
from .spec import LearnSpec

__all__ = ["ArsResult", "learn", "policy_controller"]


@dataclass
class ArsResult:
    """What a search produced.

    Attributes
    ----------
    gain : ndarray, shape (3,)
        The final M.
    returns : list of float
        Each iteration's mean return of M itself (before its update).
    wall_s : list of float
        The wall time at the end of each iteration [s].
    """

    gain: np.ndarray
    returns: list[float]
    wall_s: list[float]


def _rollout(
    env: BalanceVectorEnv, gains: np.ndarray, scale: np.ndarray, seeds: list[int]
) -> np.ndarray:
    """The return of each row's episode (rows: ``gains`` (R, 3)) from the seeded resets."""
    obs, _ = env.reset(seed=seeds)
    rows = gains.shape[0]
    total, live = np.zeros(rows), np.ones(rows, dtype=bool)
    while live.any():
        action = np.clip(np.einsum("rj,rj->r", gains, obs[:, :3] / scale), -1.0, 1.0)
        obs, reward, terminated, truncated, _ = env.step(action[:, None])
        total += np.where(live, reward, 0.0)
        live &= ~(terminated | truncated)
    return total


def learn(spec: LearnSpec, report: Callable[[int, float, float], None] | None = None) -> ArsResult:
    """Run the search of ``spec`` (module docstring); ``report(iteration, return, wall)`` after
    each iteration."""
    n, b, episodes = spec.directions, spec.top_directions, spec.episodes
    rows = (2 * n + 1) * episodes
    env = BalanceVectorEnv(num_envs=rows, autoreset_mode=AutoresetMode.DISABLED.value, **spec.env)
    scale = np.asarray(spec.observation_scale)
    rng = np.random.default_rng(spec.seed)
    gain = np.zeros(3)
    result = ArsResult(gain, [], [])
    start = time.perf_counter()
    for it in range(spec.iterations):
        deltas = rng.standard_normal((n, 3))
        episode_seeds = [int(s) for s in rng.integers(0, 2**62, size=episodes)]
        candidates = np.concatenate(
            [gain + spec.noise * deltas, gain - spec.noise * deltas, gain[None, :]]
        )
        gains = np.repeat(candidates, episodes, axis=0)
        returns = _rollout(env, gains, scale, episode_seeds * (2 * n + 1))
        per = returns.reshape(2 * n + 1, episodes).mean(axis=1)
        plus, minus, current = per[:n], per[n : 2 * n], float(per[-1])
        top = np.argsort(-np.maximum(plus, minus))[:b]
        sigma = float(np.std(np.concatenate([plus[top], minus[top]])))
        if sigma > 0.0:
            step = ((plus[top] - minus[top])[:, None] * deltas[top]).sum(axis=0)
            gain = gain + spec.step_size / (b * sigma) * step
        wall = time.perf_counter() - start
        result.returns.append(current)
        result.wall_s.append(wall)
        result.gain = gain
        if report is not None:
            report(it, current, wall)
        if wall > spec.time_budget_s:
            break
    return result


def policy_controller(gain: np.ndarray, scale: np.ndarray, supply_v: float) -> control.StateSpace:
    """The policy as a controller: the static gain ``supply_v M / s`` from (tilt, tilt_rate,
    wheel_speed) to U [V]."""
    d = (supply_v * np.asarray(gain) / np.asarray(scale)).reshape(1, 3)
    return control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 3)),
        np.zeros((1, 0)),
        d,
        inputs=["tilt", "tilt_rate", "wheel_speed"],
        outputs=["U"],
    )
