"""How long ``sbtwb`` takes to answer ``--help`` and to report a bad value.

Run: ``python bench/bench_startup.py [--repeats 5] [--json]``.

Each case is the wall time of a fresh ``sbtwb`` process (the console script's Python, the
project on ``PYTHONPATH``), from start to exit, median of ``--repeats``, interleaved with the
baseline ``python -c pass`` timed in the same run; the figure is the ratio to that baseline and
the absolute time (the goal: under 1 s on an idle machine). Every bad-value case must exit with
code 2 and one line on stderr; the benchmark checks it. Progress goes to stderr, the figures to
stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 1.0

#: (label, arguments, expected exit code)
CASES: list[tuple[str, list[str], int]] = [
    ("sbtwb --help", ["--help"], 0),
    ("sbtwb run --help", ["run", "--help"], 0),
    ("unknown scenario", ["run", "no_such_scenario"], 2),
    ("unknown controller", ["analyze", "paper_dpp"], 2),
    ("bad --supply", ["capture", "paper_r15", "--supply", "x"], 2),
    ("bad --rate", ["export", "paper_dpp4", "--rate", "-1", "--out", "c"], 2),
    ("bad --current-limit-a", ["run", "push", "--current-limit-a", "-3"], 2),
    ("unknown campaign", ["campaign", "no_such_campaign", "--out", "c"], 2),
    ("unknown option", ["validate", "--out", "v", "--no-such-option"], 2),
]


def _time(argv: list[str], env: dict[str, str], code: int | None) -> float:
    start = time.perf_counter()
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120)
    wall = time.perf_counter() - start
    if code is not None and done.returncode != code:
        raise SystemExit(f"{argv}: exit {done.returncode}, expected {code}: {done.stderr}")
    if code == 2 and len(done.stderr.strip().splitlines()) != 1:
        raise SystemExit(f"{argv}: more than one line on stderr: {done.stderr}")
    return wall


def measure(repeats: int) -> dict[str, object]:
    """The median wall times [s] of every case and of ``python -c pass``, and their ratios."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    script = "import sys; from sbtwb_sim.cli import main; sys.exit(main())"
    base: list[float] = []
    times: dict[str, list[float]] = {label: [] for label, _, _ in CASES}
    for i in range(repeats):
        print(f"round {i + 1}/{repeats}", file=sys.stderr, flush=True)
        for label, args, code in CASES:
            base.append(_time([sys.executable, "-c", "pass"], env, 0))
            times[label].append(_time([sys.executable, "-c", script, *args], env, code))
    baseline = statistics.median(base)
    rows = []
    for label, args, _ in CASES:
        wall = statistics.median(times[label])
        rows.append(
            {
                "case": label,
                "args": args,
                "wall_s": wall,
                "ratio": wall / baseline,
                "under_goal": wall < GOAL_S,
            }
        )
    return {"baseline_python_pass_s": baseline, "goal_s": GOAL_S, "cases": rows}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each case (median)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()
    result = measure(args.repeats)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"python -c pass: {result['baseline_python_pass_s']:.3f} s (median)")
    print(f"{'case':<26} {'wall s':>8} {'ratio':>7}  under {GOAL_S:g} s")
    for row in result["cases"]:  # type: ignore[union-attr]
        print(
            f"{row['case']:<26} {row['wall_s']:8.3f} {row['ratio']:7.1f}  "
            f"{'yes' if row['under_goal'] else 'NO'}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
