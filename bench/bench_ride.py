"""The paper's flywheel controllers riding the steerable bicycle: capture angle, peak voltage and
energy against the forward speed.

Run: ``python bench/bench_ride.py [--quick] [--riding] [--speeds V,...] [--json] [--png PATH]``.
For each speed (0, 1, 2, 3, 4, 5 m/s; ``--quick``: 0, 3) and each of paper_r15, paper_dpp5,
paper_dpp4, on the ``steer`` model kind (``scenarios/ride_straight_3ms.toml`` with the speed
replaced: 15 V, conditioning anti-windup, ideal sensor, the rear wheel held at the speed, the
steering servo holding straight ahead). With ``--riding`` the three riding controllers instead
(``[ride] steering``, :mod:`sbtwb_sim.riding.steering`): ``flywheel`` (paper_dpp4, steering held
straight), ``steer`` (steer into the fall alone, the flywheel's command not applied) and
``handover`` (paper_dpp4 and the steering, handed over across 1-3 m/s).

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
from sbtwb_sim.loop import simulate
from sbtwb_sim.riding import RideSettings
from sbtwb_sim.sim.scenario import load_scenario
from sbtwb_sim.wheel_parameters import WheelParameters

CONTROLLERS = ("paper_r15", "paper_dpp5", "paper_dpp4")
RIDING = {"flywheel": "hold", "steer": "lean", "handover": "handover"}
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


def _row(name: str, speed: float, label: str | None = None) -> dict:
    steering = RIDING[label] if label else "hold"
    ctrl = controllers.load(name)
    run = simulate(_config(speed, steering), ctrl, name=name)
    cap = capture_angle(
        ctrl,
        name=name,
        duration_s=5.0,
        resolution_deg=0.1,
        simulate=_simulate_at(speed, steering),
    )
    return {
        "controller": label or name,
        "speed_m_s": speed,
        "capture_angle_deg": cap.capture_angle_deg,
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="speeds 0 and 3 m/s only")
    parser.add_argument("--json", action="store_true", help="JSON instead of markdown")
    parser.add_argument("--png", help="write the figure here")
    parser.add_argument("--riding", action="store_true", help="the riding controllers")
    parser.add_argument("--speeds", help="comma-separated speeds [m/s]")
    args = parser.parse_args()
    speeds = (0.0, 3.0) if args.quick else (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    if args.speeds:
        speeds = tuple(float(v) for v in args.speeds.split(","))
    names = tuple(RIDING) if args.riding else CONTROLLERS
    rows = []
    for speed in speeds:
        for name in names:
            rows.append(_row("paper_dpp4", speed, name) if args.riding else _row(name, speed))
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
