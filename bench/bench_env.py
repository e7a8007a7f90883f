"""The Gymnasium environment's cost, side by side in one run.

Run: ``python bench/bench_env.py [--steps 2000] [--repeats 3] [--num-envs 256] [--json]``.

1. **Single environment**: ``gymnasium.make("sbtwb/Balance-v0")`` (hinge, 1 kHz loop, 0.5 ms
   physics: two MuJoCo steps per env step) against ``gymnasium.make("InvertedPendulum-v5")``
   (two 20 ms MuJoCo steps per env step), both through ``gymnasium.make``'s wrappers, the wall
   time per ``step`` (resets included when an episode ends). Ours runs a stabilising linear
   policy (the gains of ``controllers/designed_lqg.toml`` as an action, so that episodes are
   long, as in training); InvertedPendulum random actions. Goal: ours at most 1.5x theirs
   (``single_cost_vs_inverted_pendulum``).
2. **Vector environment**: the native ``num_envs``-wide vector environment
   (``vectorization_mode="vector_entry_point"``) against ``SyncVectorEnv`` of ``num_envs``
   single environments (``vectorization_mode="sync"``), the same policy, steps per second of
   the whole vector. Goal: at least 10x (``vector_speedup_vs_sync``).

Each timing is the best of ``--repeats`` (interleaved), as the machine is shared. Progress on
stderr, figures on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import gymnasium as gym
import numpy as np

import sbtwb_sim.envs  # noqa: F401  (registers sbtwb/Balance-v0)
from sbtwb_sim import controllers

GOAL_SINGLE = 1.5
GOAL_VECTOR = 10.0


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _policy() -> tuple[np.ndarray, float]:
    """designed_lqg's static gain D [V per (rad, rad/s, rad/s)] and the 15 V supply."""
    d = np.asarray(controllers.load("designed_lqg").D, dtype=float).ravel()
    return d, 15.0


def single_ours(steps: int) -> float:
    """Seconds per step of sbtwb/Balance-v0 under the linear policy."""
    d, supply = _policy()
    env = gym.make("sbtwb/Balance-v0", initial_tilt_deg=(-3.0, 3.0))
    obs, _ = env.reset(seed=0)
    t0 = time.perf_counter()
    action = np.zeros(1)
    for _ in range(steps):
        action[0] = max(-1.0, min(1.0, float(d @ obs[:3]) / supply))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    return (time.perf_counter() - t0) / steps


def single_pendulum(steps: int) -> float:
    """Seconds per step of InvertedPendulum-v5 under random actions."""
    env = gym.make("InvertedPendulum-v5")
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - t0) / steps


def vector_steps_per_s(mode: str, num_envs: int, steps: int) -> float:
    """Steps per second of a ``num_envs``-wide vector env (``mode``) under the policy."""
    d, supply = _policy()
    vec = gym.make_vec(
        "sbtwb/Balance-v0",
        num_envs=num_envs,
        vectorization_mode=mode,
        initial_tilt_deg=(-3.0, 3.0),
    )
    obs, _ = vec.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        actions = np.clip(obs[:, :3] @ d / supply, -1.0, 1.0)[:, None]
        obs, *_ = vec.step(actions)
    wall = time.perf_counter() - t0
    vec.close()
    return steps / wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="single-env steps per timing")
    parser.add_argument("--vector-steps", type=int, default=200, help="vector steps per timing")
    parser.add_argument("--num-envs", type=int, default=256, help="width of the vector envs")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per timing (best kept)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    _log(f"bench_env: {os.cpu_count()} CPUs, load average {load:.2f}")
    best = {"ours": np.inf, "pendulum": np.inf, "native": 0.0, "sync": 0.0}
    for i in range(args.repeats):
        best["ours"] = min(best["ours"], single_ours(args.steps))
        best["pendulum"] = min(best["pendulum"], single_pendulum(args.steps))
        n, k = args.num_envs, args.vector_steps
        best["native"] = max(best["native"], vector_steps_per_s("vector_entry_point", n, k))
        best["sync"] = max(best["sync"], vector_steps_per_s("sync", n, k))
        _log(f"  repeat {i + 1}/{args.repeats}")
    figures = {
        "load_average": load,
        "single_us_per_step": 1e6 * best["ours"],
        "inverted_pendulum_us_per_step": 1e6 * best["pendulum"],
        "single_cost_vs_inverted_pendulum": best["ours"] / best["pendulum"],
        "num_envs": args.num_envs,
        "vector_steps_per_s": best["native"],
        "sync_vector_steps_per_s": best["sync"],
        "vector_speedup_vs_sync": best["native"] / best["sync"],
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    ratio, speedup = figures["single_cost_vs_inverted_pendulum"], figures["vector_speedup_vs_sync"]
    print(f"load average at start {load:.2f}, best of {args.repeats}")
    print(
        f"single: {figures['single_us_per_step']:.1f} us/step against InvertedPendulum-v5 "
        f"{figures['inverted_pendulum_us_per_step']:.1f} us/step: {ratio:.2f}x "
        f"(goal <= {GOAL_SINGLE:g}x)"
    )
    print(
        f"vector ({args.num_envs} wide): {best['native']:.1f} steps/s against SyncVectorEnv "
        f"{best['sync']:.1f} steps/s: {speedup:.1f}x (goal >= {GOAL_VECTOR:g}x)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
