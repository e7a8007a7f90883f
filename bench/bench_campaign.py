"""The batched stepping kernel against one run at a time, measured side by side in one run.

Run: ``python bench/bench_campaign.py [--runs 256] [--duration 5] [--repeats 2] [--json]``.

Workload (issue 10 item 3): ``--runs`` runs of paper_dpp4, ``--duration`` s each from initial tilts
spread over [0.1, 0.9] deg, 15 V, 1 kHz Tustin loop, 0.5 ms RK4 physics, ideal sensor. It is
simulated

1. **batched**: one ``simulate_batch`` call, all bicycles in one MjModel, the controllers updated
   as one array operation per sample;
2. **one at a time**: ``simulate`` per run (a batch of one through the same kernel).

The figure is simulated bicycle-seconds per wall-second per core: ``runs * duration / wall`` in
this one process (one core; BLAS limited to one thread with threadpoolctl when installed). The
ratio batched / one-at-a-time is the goal (issue 10 target >= 5). Each timing is the best of
``--repeats``, the two interleaved, which filters out the other processes of a shared machine;
the outcomes of both paths are checked to agree. Also reported: the bare MuJoCo cost per
bicycle-step of the N-bicycle model and of a one-bicycle model (``mj_step`` alone, no controller),
which bounds what batching can gain. Progress goes to stderr, the figures to stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time

import mujoco
import numpy as np

from sbtwb_sim import controllers
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.physics.registry import MODEL_KINDS
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.sim.config import SimConfig

GOAL_RATIO = 5.0


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _blas_one_thread() -> contextlib.AbstractContextManager[object]:
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(1)


def configs(runs: int, duration: float) -> list[SimConfig]:
    """The workload: ``runs`` initial tilts in [0.1, 0.9] deg, 15 V, ideal sensor."""
    return [
        SimConfig(duration_s=duration, theta0_deg=float(t), supply_v=15.0)
        for t in np.linspace(0.1, 0.9, runs)
    ]


def bare_step_cost(n: int, steps: int = 400) -> float:
    """Seconds per bicycle-step of ``mj_step`` alone on an n-bicycle model (best of 3)."""
    model, _ = MODEL_KINDS["hinge"].build([BikeParameters()] * n, [15.0] * n)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, steps)
        best = min(best, time.perf_counter() - t0)
    return best / (steps * n)


def measure(runs: int, duration: float, repeats: int) -> dict[str, object]:
    """Best-of-``repeats`` wall times of both paths and the derived rates."""
    ctrl = controllers.load("paper_dpp4")
    cfgs = configs(runs, duration)
    best_batch = best_single = np.inf
    outcomes_batch: list[str] = []
    outcomes_single: list[str] = []
    for i in range(repeats):
        t0 = time.perf_counter()
        batch = simulate_batch(cfgs, ctrl, name="paper_dpp4")
        best_batch = min(best_batch, time.perf_counter() - t0)
        outcomes_batch = [r.outcome for r in batch]
        _log(f"  batched, repeat {i + 1}/{repeats}: {time.perf_counter() - t0:.2f} s")
        t0 = time.perf_counter()
        single = [simulate(c, ctrl, name="paper_dpp4") for c in cfgs]
        best_single = min(best_single, time.perf_counter() - t0)
        outcomes_single = [r.outcome for r in single]
        _log(f"  one at a time, repeat {i + 1}/{repeats}: {time.perf_counter() - t0:.2f} s")
    samples = runs * (round(duration * 1000) + 1)
    return {
        "runs": runs,
        "duration_s": duration,
        "batched_wall_s": best_batch,
        "single_wall_s": best_single,
        "batched_bicycle_s_per_wall_s": runs * duration / best_batch,
        "single_bicycle_s_per_wall_s": runs * duration / best_single,
        "batched_us_per_bicycle_sample": best_batch / samples * 1e6,
        "single_us_per_bicycle_sample": best_single / samples * 1e6,
        "ratio": best_single / best_batch,
        "goal_ratio": GOAL_RATIO,
        "outcomes_agree": outcomes_batch == outcomes_single,
        "outcomes": {o: outcomes_batch.count(o) for o in sorted(set(outcomes_batch))},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=256)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    with _blas_one_thread():
        _log(f"{args.runs} runs of {args.duration:g} s, batched and one at a time ...")
        result = measure(args.runs, args.duration, args.repeats)
        result["bare_us_per_bicycle_step_n"] = bare_step_cost(args.runs) * 1e6
        result["bare_us_per_bicycle_step_1"] = bare_step_cost(1) * 1e6
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
