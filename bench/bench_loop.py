"""The simulation loop's cost, measured side by side in one run.

Run: ``python bench/bench_loop.py [--repeats 5] [--runs 64] [--json]``. Three measurements:

1. **Cost per physics step.** ``simulate()`` with paper_dpp4 (10 s from 1 deg, unlimited supply,
   ideal sensor, 1 kHz loop, 0.5 ms physics: 20000 MuJoCo steps), its loop wall time
   (``RunResult.wall_s``) divided by ``physics_steps``, against two bare loops on the same compiled
   model and the same number of steps: ``mj_step(m, d)`` once per physics step from Python, and
   ``mj_step(m, d, nstep=2)`` once per loop sample (what the loop itself calls). Goal: the closed
   loop costs at most 2x the bare ``mj_step`` loop (controller, sensors and bookkeeping cost no more
   than the physics). The IMU sensor is timed too.
2. **A 10 s scenario with paper_dpp4**: ``scenarios/side_wind.toml`` (10 s, a wind, 15 V), the
   loop's wall time and the whole ``simulate()`` call (discretisation, model compilation and the
   post-processing included). Goal: under 0.3 s.
3. **A sweep of 64 runs over both cores**: the push of ``scenarios/push_sweep.toml`` with 64 forces
   from 0 to 8 N (5 s each, paper_dpp4), run serially in this process and then with a
   ``ProcessPoolExecutor`` of 2 workers; the speed-up is serial / pool wall time (pool start-up
   and imports included). Both limit BLAS to one thread per process (threadpoolctl), so that two
   workers do not oversubscribe the two cores with OpenBLAS threads.

Each timing is the best of ``--repeats`` (interleaved), which filters out the other processes of a
shared machine; the ratios compare timings taken in the same run. Progress goes to stderr, the
figures to stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import mujoco
import numpy as np

from sbtwb_sim import controllers
from sbtwb_sim.loop import simulate
from sbtwb_sim.physics.hinge import load_model
from sbtwb_sim.sim.config import SensorConfig
from sbtwb_sim.sim.scenario import load_scenario

GOAL_STEP_RATIO = 2.0
GOAL_SCENARIO_S = 0.3


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def bare_step_loop(steps: int, nstep: int, supply_v: float | None) -> float:
    """Wall time [s] of ``steps`` MuJoCo steps of the bicycle, ``nstep`` per mj_step call."""
    model = load_model(supply_v=supply_v)
    model.opt.timestep = 0.0005
    data = mujoco.MjData(model)
    data.qpos[model.joint("tilt").qposadr[0]] = np.radians(1.0)
    mujoco.mj_forward(model, data)
    step = mujoco.mj_step
    calls = steps // nstep
    t0 = time.perf_counter()
    if nstep == 1:
        for _ in range(calls):
            step(model, data)
    else:
        for _ in range(calls):
            step(model, data, nstep)
    return time.perf_counter() - t0


def step_cost(repeats: int) -> dict[str, float]:
    """Best-of-``repeats`` seconds per physics step: closed loop (ideal, IMU) and bare loops."""
    ctrl = controllers.load("paper_dpp4")
    base = replace(load_scenario("paper_initial_tilt").config, duration_s=10.0)
    imu = replace(base, sensor=SensorConfig(model="imu"))
    best = {"closed_ideal": np.inf, "closed_imu": np.inf, "bare_1": np.inf, "bare_sub": np.inf}
    steps = 0
    for i in range(repeats):
        run = simulate(base, ctrl, name="paper_dpp4")
        assert run.outcome == "balanced", run.outcome
        steps = run.physics_steps
        best["closed_ideal"] = min(best["closed_ideal"], run.wall_s / steps)
        run_imu = simulate(imu, ctrl, name="paper_dpp4")
        best["closed_imu"] = min(best["closed_imu"], run_imu.wall_s / run_imu.physics_steps)
        best["bare_1"] = min(best["bare_1"], bare_step_loop(steps, 1, None) / steps)
        best["bare_sub"] = min(best["bare_sub"], bare_step_loop(steps, 2, None) / steps)
        _log(f"  step cost, repeat {i + 1}/{repeats}")
    best["steps"] = steps
    return best


def blas_one_thread() -> contextlib.AbstractContextManager[object]:
    """Limit OpenBLAS to one thread (threadpoolctl), or do nothing if it is not installed."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(1)


def scenario_time(repeats: int) -> dict[str, float]:
    """Best-of-``repeats`` wall time of the 10 s side_wind scenario with paper_dpp4.

    Timed as ``sbtwb run`` gets it (numpy's BLAS with its default threads) and with BLAS limited
    to one thread: the loop's 1x(n+1) matrix-vector product wakes OpenBLAS's worker threads.
    """
    scenario = load_scenario("side_wind")
    cfg = scenario.config
    assert cfg.duration_s == 10.0
    ctrl = controllers.load("paper_dpp4")
    best = {"loop_s": np.inf, "call_s": np.inf, "loop_1thread_s": np.inf}
    outcome = ""
    for i in range(repeats):
        t0 = time.perf_counter()
        run = simulate(cfg, ctrl, name="paper_dpp4")
        best["call_s"] = min(best["call_s"], time.perf_counter() - t0)
        best["loop_s"] = min(best["loop_s"], run.wall_s)
        outcome = run.outcome
        with blas_one_thread():
            run1 = simulate(cfg, ctrl, name="paper_dpp4")
        best["loop_1thread_s"] = min(best["loop_1thread_s"], run1.wall_s)
        _log(f"  10 s scenario, repeat {i + 1}/{repeats}")
    return {**best, "outcome": outcome}


_WORKER: dict[str, object] = {}


def _init_worker() -> None:
    _WORKER["blas"] = blas_one_thread()  # one BLAS thread per process: no oversubscription
    _WORKER["blas"].__enter__()  # type: ignore[attr-defined]
    _WORKER["ctrl"] = controllers.load("paper_dpp4")
    _WORKER["cfg"] = load_scenario("push_sweep").config


def _one_run(force_n: float) -> tuple[float, str, float]:
    """One sweep run (in a worker or here): (force, outcome, max |theta|)."""
    if not _WORKER:
        _init_worker()
    cfg = _WORKER["cfg"]
    push = replace(cfg.pushes[0], force_n=force_n)  # type: ignore[attr-defined]
    run = simulate(replace(cfg, pushes=(push,)), _WORKER["ctrl"], name="paper_dpp4")  # type: ignore[arg-type]
    return force_n, run.outcome, run.max_abs_tilt_deg


def sweep(runs: int, workers: int) -> dict[str, float]:
    """Wall time of ``runs`` sweep runs serially and with a pool of ``workers`` processes."""
    forces = np.linspace(0.0, 8.0, runs).tolist()
    _init_worker()
    t0 = time.perf_counter()
    serial = [_one_run(f) for f in forces]
    t_serial = time.perf_counter() - t0
    _WORKER["blas"].__exit__(None, None, None)  # type: ignore[attr-defined]
    _log(f"  sweep: {runs} runs serially in {t_serial:.2f} s")
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker) as pool:
        pooled = list(pool.map(_one_run, forces, chunksize=max(1, runs // (4 * workers))))
    t_pool = time.perf_counter() - t0
    _log(f"  sweep: {runs} runs on {workers} processes in {t_pool:.2f} s")
    assert pooled == serial, "the pool's results differ from the serial ones"
    balanced = sum(o == "balanced" for _, o, _ in serial)
    return {
        "runs": runs,
        "workers": workers,
        "serial_s": t_serial,
        "pool_s": t_pool,
        "speedup": t_serial / t_pool,
        "balanced_runs": balanced,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repeats per timing (best kept)")
    parser.add_argument("--runs", type=int, default=64, help="runs of the sweep")
    parser.add_argument("--workers", type=int, default=2, help="processes of the sweep's pool")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    _log(f"bench_loop: {os.cpu_count()} CPUs, load average {load:.2f}")
    _log("1. cost per physics step")
    cost = step_cost(args.repeats)
    _log("2. 10 s scenario with paper_dpp4")
    scen = scenario_time(args.repeats)
    _log(f"3. sweep of {args.runs} runs")
    sw = sweep(args.runs, args.workers)

    ratio_1 = cost["closed_ideal"] / cost["bare_1"]
    ratio_sub = cost["closed_ideal"] / cost["bare_sub"]
    ratio_imu = cost["closed_imu"] / cost["bare_1"]
    figures = {
        "load_average": load,
        "physics_steps": cost["steps"],
        "closed_loop_us_per_step": 1e6 * cost["closed_ideal"],
        "closed_loop_imu_us_per_step": 1e6 * cost["closed_imu"],
        "bare_mj_step_us_per_step": 1e6 * cost["bare_1"],
        "bare_mj_step_nstep2_us_per_step": 1e6 * cost["bare_sub"],
        "ratio_closed_to_bare": ratio_1,
        "ratio_closed_to_bare_nstep2": ratio_sub,
        "ratio_closed_imu_to_bare": ratio_imu,
        "scenario_10s_loop_s": scen["loop_s"],
        "scenario_10s_call_s": scen["call_s"],
        "scenario_10s_loop_1blas_thread_s": scen["loop_1thread_s"],
        "scenario_10s_outcome": scen["outcome"],
        "sweep": sw,
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    ok = lambda good: "meets the goal" if good else "MISSES the goal"  # noqa: E731
    print(f"load average at start: {load:.2f} (best of {args.repeats} repeats)")
    print(f"1. cost per physics step ({cost['steps']} steps, 10 s, paper_dpp4):")
    print(f"   closed loop, ideal sensor   {1e6 * cost['closed_ideal']:7.2f} us/step")
    print(f"   closed loop, IMU            {1e6 * cost['closed_imu']:7.2f} us/step")
    print(f"   bare mj_step loop           {1e6 * cost['bare_1']:7.2f} us/step")
    print(f"   bare mj_step, nstep=2       {1e6 * cost['bare_sub']:7.2f} us/step")
    print(
        f"   ratio closed / bare mj_step = {ratio_1:.2f}x (goal <= {GOAL_STEP_RATIO:g}x: "
        f"{ok(ratio_1 <= GOAL_STEP_RATIO)}); IMU {ratio_imu:.2f}x; "
        f"against nstep=2 {ratio_sub:.2f}x"
    )
    print("2. 10 s scenario (side_wind.toml) with paper_dpp4:")
    print(
        f"   loop {scen['loop_s']:.3f} s, whole simulate() {scen['call_s']:.3f} s "
        f"(goal < {GOAL_SCENARIO_S:g} s: {ok(scen['loop_s'] < GOAL_SCENARIO_S)}), "
        f"outcome {scen['outcome']}; with BLAS on one thread the loop takes "
        f"{scen['loop_1thread_s']:.3f} s"
    )
    print(f"3. sweep of {sw['runs']} runs (push 0-8 N, 5 s each, paper_dpp4):")
    print(
        f"   serial {sw['serial_s']:.2f} s, {sw['workers']} processes {sw['pool_s']:.2f} s: "
        f"speed-up {sw['speedup']:.2f}x ({sw['balanced_runs']} of {sw['runs']} balanced)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
