"""Time of `sbtwb identify` on a 30 s log, against the simulation that wrote the log.

Run: ``python bench/bench_identify.py [--bikes 0 3] [--json]``. For Table I and each hidden
bicycle (seeded, up to +-30 % from Table I: ``tests/ident_truth.py``), the identification
scenario is simulated and logged (``sbtwb run identification --log-csv``'s machinery; the
baseline, timed in the same run), then identified without the current column (the default
fit, every core). It prints the wall and processor time of each, their ratio, and the errors of
the identified combinations. Progress on stderr, the table (or JSON) on stdout.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from ident_truth import hidden_bike, truth_combinations, truth_log

from sbtwb_sim.ident.fit import identify
from sbtwb_sim.plant import BikeParameters

COMBINATIONS = ("A21_1_s2", "B2_rad_s2_v", "A23_1_s", "inertia_ratio", "aK_v_s_rad")


def _row(seed: int | None, folder: Path) -> dict[str, object]:
    bike = BikeParameters() if seed is None else hidden_bike(seed)
    t0, c0 = time.perf_counter(), time.process_time()
    log, outcome = truth_log(bike, folder / f"bike{seed}.csv")
    log_wall, log_cpu = time.perf_counter() - t0, time.process_time() - c0
    result = identify(dataclasses.replace(log, current_a=None), BikeParameters(), quiet=True)
    truth = truth_combinations(bike)
    return {
        "bike": "Table I" if seed is None else f"hidden {seed}",
        "outcome": outcome,
        "log_wall_s": log_wall,
        "log_cpu_s": log_cpu,
        "identify_wall_s": result.seconds,
        "identify_cpu_s": result.cpu_seconds,
        "x_baseline": result.seconds / log_wall,
        "errors_pct": {k: 100 * (result.combos[k] / truth[k] - 1) for k in COMBINATIONS},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bikes", type=int, nargs="*", default=[0, 3], help="hidden seeds")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for seed in [None, *args.bikes]:
            print(f"bench_identify: {'Table I' if seed is None else seed}", file=sys.stderr)
            rows.append(_row(seed, Path(folder)))
    if args.json:
        print(json.dumps({"cores": os.cpu_count(), "rows": rows}, indent=2))
        return 0
    print(f"cores: {os.cpu_count()}")
    print("| bike | log wall s | identify wall s | identify CPU s | x baseline | worst error % |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        worst = max(abs(v) for v in r["errors_pct"].values())  # type: ignore[union-attr]
        print(
            f"| {r['bike']} | {r['log_wall_s']:.1f} | {r['identify_wall_s']:.1f} | "
            f"{r['identify_cpu_s']:.1f} | {r['x_baseline']:.1f} | {worst:.2f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
