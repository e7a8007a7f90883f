"""What writing a Rerun recording adds to a run's wall time (the issue's goal: at most 30 %).

Run: ``python bench/bench_recording.py [--scenario push ...] [--repeats 5] [--cli 3]``.

In one process, for each scenario, every repeat simulates all of its runs (the scenario's
controllers and sweep values, as ``sbtwb run`` does) and then writes them into one ``.rrd`` with
:func:`sbtwb_sim.recording.write_recording`, as ``sbtwb run --rrd`` does. The table gives the
medians of the simulation time (the loop of every run, plus the controller set-up) and of the
writing time, and the median over repeats of the ratio (simulate + write) / simulate: the
recording's overhead on the same runs timed side by side, which is robust to machine load
(absolute times are not).

The first recording of a process also pays one-time costs: importing the Rerun SDK and the first
use of its blueprint and archetype classes. They are timed separately (before the repeats), and,
with ``--cli N``, the whole command ``sbtwb run SCENARIO`` is timed N times with and without
``--rrd`` in fresh processes (interpreter start, imports, everything). Progress goes to stderr,
the tables to stdout.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

T0 = time.perf_counter()
from sbtwb_sim.commands.run import make_jobs, resolve_controllers  # noqa: E402
from sbtwb_sim.loop import simulate  # noqa: E402
from sbtwb_sim.physics.hinge import load_model  # noqa: E402
from sbtwb_sim.sim.scenario import load_scenario  # noqa: E402

T_BASE_IMPORTS = time.perf_counter() - T0


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def simulate_all(scenario, jobs):
    t0 = time.perf_counter()
    results = [
        simulate(job.variant.config, job.system, name=job.name, params=scenario.params)
        for job in jobs
    ]
    return results, time.perf_counter() - t0


def write(path: Path, scenario, jobs, results, model) -> float:
    from sbtwb_sim.recording import write_recording

    t0 = time.perf_counter()
    write_recording(
        path,
        scenario,
        results,
        model=model,
        configs=[job.variant.config for job in jobs],
        controllers=[job.system for job in jobs],
    )
    return time.perf_counter() - t0


def one_time_costs(out: Path) -> dict[str, float]:
    """Import of rerun and of the recording package, then a first tiny recording's extra cost."""
    t0 = time.perf_counter()
    import rerun  # noqa: F401

    t1 = time.perf_counter()
    import sbtwb_sim.recording.writer  # noqa: F401
    from sbtwb_sim.recording import blueprint, events, geometry, scene, series, static  # noqa: F401

    t2 = time.perf_counter()
    scenario = load_scenario("paper_initial_tilt")
    jobs = make_jobs(scenario, resolve_controllers(scenario, ["paper_dpp4"]))
    results, _ = simulate_all(scenario, jobs)
    model = load_model(scenario.params)
    first = write(out / "first.rrd", scenario, jobs, results, model)
    second = write(out / "second.rrd", scenario, jobs, results, model)
    return {
        "import rerun": t1 - t0,
        "import sbtwb_sim.recording": t2 - t1,
        "first recording (minus a later identical one)": first - second,
    }


def bench_scenario(name: str, repeats: int, out: Path) -> dict[str, float]:
    scenario = load_scenario(name)
    jobs = make_jobs(scenario, resolve_controllers(scenario, None))
    model = load_model(scenario.params)
    sims, writes, ratios = [], [], []
    rows = 0
    for r in range(repeats):
        results, t_sim = simulate_all(scenario, jobs)
        t_write = write(out / f"{name}.rrd", scenario, jobs, results, model)
        sims.append(t_sim)
        writes.append(t_write)
        ratios.append((t_sim + t_write) / t_sim)
        rows = sum(len(res.time_s) for res in results)
        log(f"  {name} repeat {r + 1}/{repeats}: simulate {t_sim:.3f} s, write {t_write:.3f} s")
    return {
        "runs": len(jobs),
        "samples": rows,
        "simulate_s": statistics.median(sims),
        "write_s": statistics.median(writes),
        "ratio": statistics.median(ratios),
        "worst_ratio": max(ratios),
        "size_mb": (out / f"{name}.rrd").stat().st_size / 1e6,
    }


def bench_cli(name: str, repeats: int, out: Path) -> tuple[float, float]:
    """Median wall time of ``sbtwb run NAME`` without and with ``--rrd``, fresh processes."""
    base = [sys.executable, "-m", "sbtwb_sim.cli", "run", name]
    plain, recorded = [], []
    for r in range(repeats):
        for cmd, times in (
            (base, plain),
            ([*base, "--rrd", str(out / f"cli_{name}.rrd")], recorded),
        ):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
        log(
            f"  cli {name} repeat {r + 1}/{repeats}: "
            f"{plain[-1]:.2f} s, with --rrd {recorded[-1]:.2f} s"
        )
    return statistics.median(plain), statistics.median(recorded)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario",
        action="append",
        help="scenario name or file (repeatable; default: push, paper_initial_tilt, "
        "sensor_noise, load_change)",
    )
    parser.add_argument("--repeats", type=int, default=5, help="repeats per scenario (default 5)")
    parser.add_argument(
        "--cli",
        type=int,
        default=0,
        metavar="N",
        help="also time the command line N times with and without --rrd (default 0: skip)",
    )
    args = parser.parse_args(argv)
    names = args.scenario or ["push", "paper_initial_tilt", "sensor_noise", "load_change"]
    with tempfile.TemporaryDirectory(prefix="bench_recording_") as tmp:
        out = Path(tmp)
        log("one-time costs ...")
        once = one_time_costs(out)
        results = {}
        for name in names:
            log(f"{name} ...")
            results[name] = bench_scenario(name, args.repeats, out)
        cli = {}
        for name in names if args.cli else []:
            log(f"cli {name} ...")
            cli[name] = bench_cli(name, args.cli, out)

    print(f"Recording overhead, in one process, median of {args.repeats} repeats")
    print("(ratio = (simulate + write) / simulate, per repeat; goal <= 1.30)")
    print()
    head = (
        f"{'scenario':<20} {'runs':>4} {'samples':>8} {'simulate s':>10} {'write s':>8} "
        f"{'ms/run':>7} {'ratio':>6} {'worst':>6} {'MB':>6}"
    )
    print(head)
    print("-" * len(head))
    for name, r in results.items():
        print(
            f"{name:<20} {r['runs']:>4} {r['samples']:>8} {r['simulate_s']:>10.3f} "
            f"{r['write_s']:>8.3f} {1000 * r['write_s'] / r['runs']:>7.1f} {r['ratio']:>6.3f} "
            f"{r['worst_ratio']:>6.3f} {r['size_mb']:>6.2f}"
        )
    print()
    print("One-time costs of the first recording in a process [s]:")
    print(f"  (for reference: importing sbtwb_sim's simulation stack took {T_BASE_IMPORTS:.3f} s)")
    for key, value in once.items():
        print(f"  {key:<48} {value:.3f}")
    if cli:
        print()
        print(f"Whole command in a fresh process, median of {args.cli} [s]:")
        print(f"{'scenario':<20} {'sbtwb run':>10} {'--rrd':>8} {'ratio':>6}")
        for name, (plain, recorded) in cli.items():
            print(f"{name:<20} {plain:>10.2f} {recorded:>8.2f} {recorded / plain:>6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
