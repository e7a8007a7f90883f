"""How a campaign scales with the number of workers (issue 10's campaign target).

Runs ``campaigns/paper_uncertainty.toml`` with DPP4 and R15 (5 s each) for ``--samples``
samples, once per entry of ``--workers`` (a local process pool; 1 runs in this process) and
optionally on a Dask LocalCluster, and times each whole execution (pool start-up included,
report excluded). The baseline, timed in the same run, is ``simulate()`` called serially in this
process on the first ``--baseline-runs`` runs of the same campaign. Every arm's table must equal
the first one's row for row (``wall_s`` excluded).

    python bench/bench_campaign_scale.py [--samples 10000] [--workers 1 2] [--dask-local 2]
        [--baseline-runs 16] [--json]

Prints a table, or with ``--json`` one document; the target is 10,000 x 2 runs in <= 180 s.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from sbtwb_sim import controllers
from sbtwb_sim.campaign.runner import run_campaign
from sbtwb_sim.campaign.sampling import draw
from sbtwb_sim.campaign.spec import load_campaign, with_controllers
from sbtwb_sim.loop import simulate

TARGET_S = 180.0
PAIR = ("paper_dpp4", "paper_r15")


def _rows(table) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in table.to_pylist()]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--dask-local", type=int, default=None)
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--baseline-runs", type=int, default=16)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    campaign = with_controllers(load_campaign("paper_uncertainty"), list(PAIR))
    runs = args.samples * len(PAIR)
    duration = campaign.scenario.config.duration_s

    samples = draw(campaign, max(args.baseline_runs, 1))
    systems = [controllers.load(n) for n in PAIR]
    t0 = time.perf_counter()
    for k in range(args.baseline_runs):
        i, c = k // 2, k % 2
        simulate(samples.configs[i], systems[c], name=PAIR[c], params=samples.params[i])
    baseline = args.baseline_runs / (time.perf_counter() - t0)
    print(f"baseline: simulate() serially, {baseline:.2f} runs/s", file=sys.stderr)

    arms: list[tuple[str, dict]] = [(f"pool-{w}", {"workers": w}) for w in args.workers]
    if args.dask_local:
        arms.append((f"dask-{args.dask_local}", {"dask_local": args.dask_local}))
    results = {}
    reference = None
    for label, options in arms:
        with tempfile.TemporaryDirectory() as folder:
            t0 = time.perf_counter()
            run = run_campaign(
                campaign,
                Path(folder) / "out",
                samples=args.samples,
                batch_size=args.batch_size,
                **options,
            )
            wall = time.perf_counter() - t0
        rows = _rows(run.table)
        reference = rows if reference is None else reference
        results[label] = {
            "executor": run.executor,
            "wall_s": wall,
            "runs_per_s": runs / wall,
            "bicycle_s_per_wall_s": runs * duration / wall,
            "speedup_vs_baseline": runs / wall / baseline,
            "identical_to_first": rows == reference,
            "meets_target": args.samples >= 10_000 and wall <= TARGET_S,
        }
        print(f"{label}: {wall:.1f} s, {runs / wall:.1f} runs/s", file=sys.stderr)
    doc = {
        "samples": args.samples,
        "runs": runs,
        "duration_s": duration,
        "baseline_runs_per_s": baseline,
        "target_s": TARGET_S,
        "arms": results,
    }
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{args.samples} samples x {len(PAIR)} controllers = {runs} runs of {duration:g} s")
    print(f"baseline (simulate() serially): {baseline:.2f} runs/s")
    print("arm          wall s   runs/s   x baseline  identical  <= 180 s (10k)")
    for label, r in results.items():
        print(
            f"{label:<12} {r['wall_s']:7.1f}  {r['runs_per_s']:7.1f}  "
            f"{r['speedup_vs_baseline']:9.2f}  {r['identical_to_first']!s:9}  {r['meets_target']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
