"""The paper's flywheel controllers riding the steerable bicycle: capture angle, peak voltage and
energy against the forward speed.

Run: ``python bench/bench_ride.py [--quick] [--riding] [--speeds V,...] [--json] [--png PATH]``.
For each speed (0, 1, 2, 3, 4, 5 m/s; ``--quick``: 0, 3) and each of paper_r15, paper_dpp5,
paper_dpp4, on the ``steer`` model kind (``scenarios/ride_straight_3ms.toml`` with the speed
replaced: 15 V, conditioning anti-windup, ideal sensor, the rear wheel held at the speed, the
steering servo holding straight ahead). With ``--riding`` the three riding controllers instead
(``[ride] steering``, :mod:`sbtwb_sim.riding.steering`): ``flywheel`` (paper_dpp4, steering held
straight), ``steer`` (steer into the fall alone, the flywheel's command not applied) and
``handover`` (paper_dpp4 below 2.5 m/s, the steering at and above); ``--only`` picks some of
them. With ``--grid-s S`` the capture angle is found on a grid of batched S-second trials (1 deg
steps to ``--grid-top``, default 15 deg, then 0.1 deg steps) instead of by bisection: the same
definition, fewer sequential runs.

- the **capture angle** (:func:`sbtwb_sim.capture.capture_angle`, 5 s trials, 0.1 deg
  resolution): the largest initial tilt that comes back to ``balanced``;
- from the paper's 1 deg start, 5 s: the largest applied |U| [V], the motor's energy [J]
  (``RunResult.energy_j``) and the settling time [s].

Progress goes to stderr, a markdown table to stdout (JSON with ``--json``), and with ``--png`` a
figure of the three quantities against speed.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np

from sbtwb_sim import controllers
from sbtwb_sim.capture import capture_angle
from sbtwb_sim.loop import simulate, simulate_batch
from sbtwb_sim.riding import RideSettings
from sbtwb_sim.sim.scenario import load_scenario
from sbtwb_sim.wheel_parameters import WheelParameters

CONTROLLERS = ("paper_r15", "paper_dpp5", "paper_dpp4")
RIDING = {"flywheel": "hold", "steer": "lean", "handover": "handover"}
GRID_TOP_DEG = 15.0  # the grid's last start [deg]; --grid-top
"""The riding controllers: label -> ``[ride] steering`` (each with paper_dpp4's flywheel)."""


def _config(speed: float, steering: str = "hold"):
    base = load_scenario("ride_straight_3ms").config
    ride = RideSettings(steering=steering)
    return replace(base, wheels=WheelParameters(forward_speed_m_s=speed), ride=ride)


def _simulate_at(speed: float, steering: str = "hold"):
    """``simulate`` on the steer kind rolling at ``speed`` (for the capture search)."""

    def run(config, controller, **kwargs):
        riding = replace(
            config,
            loop=replace(config.loop, model="steer"),
            wheels=WheelParameters(forward_speed_m_s=speed),
            ride=RideSettings(steering=steering),
        )
        return simulate(riding, controller, **kwargs)

    return run


def _grid_capture(
    ctrl, name: str, speed: float, steering: str, trial_s: float, top: float = 15.0
) -> float:
    """The capture angle [deg] on a grid, in two batches: 1 deg steps up to ``top`` deg, then
    0.1 deg steps inside the first failing step; the largest start with every smaller one
    ``balanced`` (the definition :func:`sbtwb_sim.capture.capture_angle` bisects for)."""

    def balanced(thetas: np.ndarray) -> np.ndarray:
        base = replace(_config(speed, steering), duration_s=trial_s)
        configs = [replace(base, theta0_deg=float(t)) for t in thetas]
        runs = simulate_batch(configs, ctrl, name=name)
        return np.array([r.outcome == "balanced" for r in runs])

    def last_good(thetas: np.ndarray, ok: np.ndarray, below: float) -> float:
        bad = np.flatnonzero(~ok)
        return (
            float(thetas[bad[0] - 1])
            if bad.size and bad[0] > 0
            else (below if bad.size else float(thetas[-1]))
        )

    coarse = np.arange(1.0, top + 0.5, 1.0)
    low = last_good(coarse, balanced(coarse), 0.0)
    if low >= coarse[-1]:
        return low
    fine = np.round(np.arange(low + 0.1, low + 1.0, 0.1), 6)
    return last_good(fine, balanced(fine), low)


def _row(name: str, speed: float, label: str | None = None, grid_s: float = 0.0) -> dict:
    steering = RIDING[label] if label else "hold"
    ctrl = controllers.load(name)
    run = simulate(_config(speed, steering), ctrl, name=name)
    if grid_s:
        captured = _grid_capture(ctrl, name, speed, steering, grid_s, GRID_TOP_DEG)
    else:
        captured = capture_angle(
            ctrl,
            name=name,
            duration_s=5.0,
            resolution_deg=0.1,
            simulate=_simulate_at(speed, steering),
        ).capture_angle_deg
    return {
        "controller": label or name,
        "speed_m_s": speed,
        "capture_angle_deg": captured,
        "outcome_1deg": run.outcome,
        "max_abs_voltage_v": run.max_abs_voltage_v,
        "energy_j": run.energy_j,
        "settling_time_s": run.settling_time_s,
    }


def _figure(rows: list[dict], path: str, names: tuple[str, ...] = CONTROLLERS) -> None:
    import matplotlib.pyplot as plt

    from sbtwb_sim.plotting import save_png

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    keys = (
        ("capture_angle_deg", "capture angle [deg]"),
        ("max_abs_voltage_v", "peak |U| from 1 deg [V]"),
        ("energy_j", "energy from 1 deg, 5 s [J]"),
    )
    for name in names:
        mine = [r for r in rows if r["controller"] == name]
        v = np.array([r["speed_m_s"] for r in mine])
        for ax, (key, label) in zip(axes, keys, strict=True):
            ax.plot(v, [r[key] for r in mine], marker="o", label=name)
            ax.set_xlabel("forward speed [m/s]")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
    axes[0].legend()
    fig.suptitle(
        "Riding controllers on the steerable bicycle (steer kind)"
        if names != CONTROLLERS
        else "Flywheel controllers on the steerable bicycle (steer kind, servo straight ahead)"
    )
    fig.tight_layout()
    save_png(fig, path, dpi=110)


def _merged(paths: list[str]) -> list[dict]:
    """The rows of earlier ``--json`` outputs, one per (controller, speed), later files
    replacing earlier ones, sorted by speed."""
    rows: dict[tuple[str, float], dict] = {}
    for path in paths:
        with open(path, encoding="utf-8") as handle:
            for row in json.load(handle):
                rows[(row["controller"], row["speed_m_s"])] = row
    return sorted(rows.values(), key=lambda r: (r["speed_m_s"], r["controller"]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="speeds 0 and 3 m/s only")
    parser.add_argument("--json", action="store_true", help="JSON instead of markdown")
    parser.add_argument("--png", help="write the figure here")
    parser.add_argument("--riding", action="store_true", help="the riding controllers")
    parser.add_argument("--speeds", help="comma-separated speeds [m/s]")
    parser.add_argument("--only", help="the riding controllers to run (comma-separated)")
    parser.add_argument(
        "--grid-s",
        type=float,
        default=0.0,
        help="capture on a 1 deg then 0.1 deg grid of batched trials of this length [s]",
    )
    parser.add_argument("--grid-top", type=float, default=15.0, help="last grid start [deg]")
    parser.add_argument(
        "--rows", nargs="+", help="no runs: the rows of earlier --json outputs (later win)"
    )
    args = parser.parse_args()
    global GRID_TOP_DEG
    GRID_TOP_DEG = args.grid_top
    speeds = (0.0, 3.0) if args.quick else (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    if args.speeds:
        speeds = tuple(float(v) for v in args.speeds.split(","))
    names = tuple(RIDING) if args.riding else CONTROLLERS
    if args.only:
        names = tuple(args.only.split(","))
    rows = _merged(args.rows) if args.rows else []
    if args.rows:
        names = tuple(dict.fromkeys(r["controller"] for r in rows))
        speeds = ()
    for speed in speeds:
        for name in names:
            label = name if args.riding else None
            rows.append(_row("paper_dpp4" if args.riding else name, speed, label, args.grid_s))
            print(f"{name} {speed} m/s: {rows[-1]['capture_angle_deg']} deg", file=sys.stderr)
    if args.png:
        _figure(rows, args.png, names)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print("| speed [m/s] | controller | capture [deg] | 1 deg: outcome | peak U [V] | energy [J] |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['speed_m_s']:g} | {r['controller']} | {r['capture_angle_deg']:.2f} | "
            f"{r['outcome_1deg']} | {r['max_abs_voltage_v']:.2f} | {r['energy_j']:.1f} |"
        )


if __name__ == "__main__":
    main()
