"""Energy per minute of balancing: the paper's and the designed controllers under two scenarios.

Run: ``python bench/bench_energy.py [--duration 30] [--json]``. For each controller (paper_r15,
paper_dpp4, paper_dpp5, designed_lqg, designed_hinf_dpp) and each scenario:

- ``sensor_noise`` (0.5 deg start, IMU with noise and gyro bias, encoder, 15 V) run for
  ``--duration`` seconds instead of its 5 s: the recovery from the start and then the steady
  balancing on a noisy, biased sensor;
- ``push`` as shipped (5 s, upright start, a 5 N x 0.1 s push at 1 s, ideal sensor, 15 V): one
  push recovery.

It prints the outcome, the energy drawn (``energy_j``, the net integral of U i; regeneration
counts negative), the mean power, the energy per minute (mean power x 60 s), the peak current
and, for ``sensor_noise``, the mean power over the last half of the run (the steady state,
from the recorded U and i). Progress on stderr, the table (or JSON) on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np

from sbtwb_sim import controllers
from sbtwb_sim.loop import simulate
from sbtwb_sim.sim.scenario import load_scenario

CONTROLLERS = ("paper_r15", "paper_dpp4", "paper_dpp5", "designed_lqg", "designed_hinf_dpp")


def _row(scenario: str, name: str, duration: float | None) -> dict[str, object]:
    loaded = load_scenario(scenario)
    config = loaded.config if duration is None else replace(loaded.config, duration_s=duration)
    run = simulate(config, controllers.load(name), name=name, params=loaded.params)
    half = run.time_s.size // 2
    power = run.voltage_applied_v * run.current_a
    return {
        "scenario": scenario,
        "controller": name,
        "duration_s": float(run.time_s[-1]),
        "outcome": run.outcome,
        "energy_j": run.energy_j,
        "mean_power_w": run.mean_power_w,
        "energy_per_minute_j": 60.0 * run.mean_power_w,
        "peak_current_a": run.peak_current_a,
        "late_mean_power_w": float(np.mean(power[half:])),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="sensor_noise's length [s]")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for scenario, duration in (("sensor_noise", args.duration), ("push", None)):
        for name in CONTROLLERS:
            print(f"{scenario} {name} ...", file=sys.stderr, flush=True)
            rows.append(_row(scenario, name, duration))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    head = "| scenario | controller | s | outcome | energy J | mean W | J/min | peak A | late W |"
    print(head)
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['scenario']} | {r['controller']} | {r['duration_s']:.0f} | {r['outcome']} | "
            f"{r['energy_j']:.1f} | {r['mean_power_w']:.2f} | {r['energy_per_minute_j']:.0f} | "
            f"{r['peak_current_a']:.1f} | {r['late_mean_power_w']:.3f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
