"""The wheels model's cost per physics step against the hinge model's, and its timestep convergence.

Run: ``python bench/bench_wheels.py [--repeats 3] [--json]``. Two measurements:

1. **Cost per physics step**, wheels / hinge, timed in the same run (best of ``--repeats``,
   interleaved): ``simulate()`` of paper_dpp4 on ``scenarios/initial_tilt_15v.toml`` (5 s from
   1 deg, 15 V, 1 kHz loop, 0.5 ms physics: 10000 MuJoCo steps), ``RunResult.wall_s /
   physics_steps``; and a bare loop of ``mujoco.mj_step(m, d, 2)`` on each compiled model at rest
   upright (the wheels on the floor, two contacts) for the same number of steps.
2. **Timestep convergence** of the wheels model: the same experiment (and the slipping push of
   ``scenarios/wheels_low_friction_push.toml`` at 40 N) at ``physics_dt_s`` = 1, 0.5, 0.25,
   0.125 and 0.0625 ms (each divides the 1 ms loop period; MuJoCo's contact time constant 5 ms
   stays above 2 dt). Each step is compared with half of it: NRMS of theta (the finer run as the
   reference, normalised by its peak |theta|) and, for the push, the final tyre slip.
   **Criterion**: a step has converged when halving it changes theta by at most 0.1 % NRMS, the
   outcome not at all and the final slip by at most 0.5 mm. The hinge model is run the same way
   as the reference for what RK4 alone gives.

With ``--scenarios`` it measures instead the outcomes of the shipped wheels scenarios that
``scenarios/README.md`` reports: every run of ``wheels_low_friction_push`` (and the same pushes on
mu = 0.8 and on the hinge model), ``wheels_lift``, ``wheels_rolling_push`` (and standing still, and
on the hinge) and ``wheels_crown_10mm``/``_20mm`` (and on the hinge), with the tyres' slip and
lift from :func:`sbtwb_sim.physics.wheels.tyre_track`.

Progress goes to stderr, the figures to stdout (a table, or JSON with ``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace

import mujoco

from sbtwb_sim import controllers
from sbtwb_sim.loop import simulate
from sbtwb_sim.physics.hinge import load_model
from sbtwb_sim.physics.tyres import tyre_track
from sbtwb_sim.physics.wheels_build import load_wheels_model
from sbtwb_sim.physics.wheels_pose import place_upright
from sbtwb_sim.sim.scenario import load_scenario
from sbtwb_sim.validation.linear import normalized_rms_error

STEPS_MS = (1.0, 0.5, 0.25, 0.125, 0.0625)
THETA_TOL = 1e-3
SLIP_TOL_M = 5e-4


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def bare_steps(kind: str, steps: int) -> float:
    """Seconds per ``mj_step`` of a model at rest upright, 2 steps per call."""
    if kind == "hinge":
        model = load_model()
        data = mujoco.MjData(model)
    else:
        model = load_wheels_model()
        data = mujoco.MjData(model)
        place_upright(model, data, 0.0)
    model.opt.timestep = 0.0005
    mujoco.mj_forward(model, data)
    t0 = time.perf_counter()
    for _ in range(steps // 2):
        mujoco.mj_step(model, data, 2)
    return (time.perf_counter() - t0) / steps


def step_cost(repeats: int) -> dict[str, float]:
    """Best-of-``repeats`` cost per physics step [s] of both models, closed loop and bare."""
    ctrl = controllers.load("paper_dpp4")
    base = load_scenario("initial_tilt_15v").config
    best = {k: math.inf for k in ("closed_hinge", "closed_wheels", "bare_hinge", "bare_wheels")}
    for i in range(repeats):
        _log(f"step cost: repeat {i + 1}/{repeats}")
        for kind in ("hinge", "wheels"):
            run = simulate(replace(base, model=kind), ctrl, name="paper_dpp4")
            best[f"closed_{kind}"] = min(best[f"closed_{kind}"], run.wall_s / run.physics_steps)
            best[f"bare_{kind}"] = min(best[f"bare_{kind}"], bare_steps(kind, run.physics_steps))
    best["closed_ratio"] = best["closed_wheels"] / best["closed_hinge"]
    best["bare_ratio"] = best["bare_wheels"] / best["bare_hinge"]
    return best


def convergence() -> list[dict[str, object]]:
    """Each case at every step of STEPS_MS, compared with half the step."""
    ctrl = controllers.load("paper_dpp4")
    tilt = load_scenario("initial_tilt_15v").config
    push = load_scenario("wheels_low_friction_push").variants[-1].config  # 40 N: it slides
    cases = [
        ("hinge 1 deg 15 V", replace(tilt, model="hinge")),
        ("wheels 1 deg 15 V", replace(tilt, model="wheels")),
        ("wheels push 40 N, mu 0.1", push),
    ]
    rows = []
    for label, cfg in cases:
        runs = []
        for dt_ms in STEPS_MS:
            _log(f"convergence: {label}, dt = {dt_ms} ms")
            runs.append(simulate(replace(cfg, physics_dt_s=dt_ms * 1e-3), ctrl, name="paper_dpp4"))
        for (dt_ms, coarse), fine in zip(zip(STEPS_MS, runs, strict=False), runs[1:], strict=False):
            nrms = normalized_rms_error(coarse.tilt_rad, fine.tilt_rad)
            slip = None
            if cfg.loop.model == "wheels":
                slip_c, _ = tyre_track(coarse, cfg.wheels)
                slip_f, _ = tyre_track(fine, cfg.wheels)
                slip = float(abs(slip_c[-1] - slip_f[-1]))
            converged = (
                nrms <= THETA_TOL
                and coarse.outcome == fine.outcome
                and (slip is None or slip <= SLIP_TOL_M)
            )
            rows.append(
                {
                    "case": label,
                    "dt_ms": dt_ms,
                    "outcome": coarse.outcome,
                    "nrms_vs_half": nrms,
                    "slip_change_m": slip,
                    "converged": converged,
                }
            )
    return rows


def _figures(run: object, cfg: object) -> dict[str, object]:
    out: dict[str, object] = {
        "outcome": run.outcome,  # type: ignore[attr-defined]
        "max_tilt_deg": run.max_abs_tilt_deg,  # type: ignore[attr-defined]
        "settling_s": run.settling_time_s,  # type: ignore[attr-defined]
        "fall_s": run.fall_time_s,  # type: ignore[attr-defined]
        "saturated": run.saturated_fraction,  # type: ignore[attr-defined]
    }
    if cfg.loop.model == "wheels":  # type: ignore[attr-defined]
        slip, lift = tyre_track(run, cfg.wheels)  # type: ignore[arg-type, attr-defined]
        out.update(
            slip_max_mm=1e3 * float(max(abs(slip.min()), abs(slip.max()))),
            slip_end_mm=1e3 * float(slip[-1]),
            lift_max_mm=1e3 * float(lift.max()),
            airborne_s=float((lift > 1e-3).sum()) / cfg.loop.loop_rate_hz,  # type: ignore[attr-defined]
        )
    return out


def scenario_outcomes() -> list[dict[str, object]]:
    """The measured outcomes of the shipped wheels scenarios (and their comparisons)."""
    from sbtwb_sim.wheel_parameters import WheelParameters

    rows = []
    names = (
        "wheels_low_friction_push",
        "wheels_lift",
        "wheels_rolling_push",
        "wheels_crown_10mm",
        "wheels_crown_20mm",
    )
    for name in names:
        scenario = load_scenario(name)
        for ctrl_name in scenario.controllers:
            ctrl = controllers.load(ctrl_name)
            for variant in scenario.variants:
                _log(f"{name}: {ctrl_name} {variant.label}")
                cfg = variant.config
                run = simulate(cfg, ctrl, name=ctrl_name)
                row: dict[str, object] = {
                    "scenario": name,
                    "controller": ctrl_name,
                    "variant": variant.label,
                    "wheels": _figures(run, cfg),
                }
                others = {}
                if name == "wheels_low_friction_push":
                    others["mu_0.8"] = replace(cfg, wheels=replace(cfg.wheels, friction=0.8))
                if name == "wheels_rolling_push":
                    others["standing"] = replace(
                        cfg, wheels=replace(cfg.wheels, forward_speed_m_s=0.0)
                    )
                if name != "wheels_lift":
                    others["hinge"] = replace(cfg, model="hinge", wheels=WheelParameters())
                for label, other in others.items():
                    o = simulate(other, ctrl, name=ctrl_name)
                    row[label] = _figures(o, other)
                    row[label]["nrms_wheels_vs_this"] = normalized_rms_error(  # type: ignore[index]
                        run.tilt_rad, o.tilt_rad
                    )
                if name == "wheels_rolling_push":
                    frame = run.body_names.index("frame")
                    x = run.body_pos_m[:, frame, 0]
                    row["travel_m"] = float(x[-1] - x[0])
                rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    parser.add_argument(
        "--scenarios", action="store_true", help="measure the shipped wheels scenarios instead"
    )
    args = parser.parse_args(argv)
    if args.scenarios:
        print(json.dumps(scenario_outcomes(), indent=2))
        return 0
    cost = step_cost(args.repeats)
    rows = convergence()
    if args.json:
        print(json.dumps({"step_cost": cost, "convergence": rows}, indent=2))
        return 0
    print("cost per physics step (best of repeats, same run)")
    for kind in ("hinge", "wheels"):
        print(
            f"  {kind:<7} closed loop {cost[f'closed_{kind}'] * 1e6:7.2f} us, "
            f"bare mj_step {cost[f'bare_{kind}'] * 1e6:7.2f} us"
        )
    print(
        f"  wheels / hinge: closed loop {cost['closed_ratio']:.2f}x, "
        f"bare mj_step {cost['bare_ratio']:.2f}x"
    )
    print()
    print(
        f"timestep convergence (halve dt; converged: theta NRMS <= {THETA_TOL:.1%}, same outcome, "
        f"final slip within {SLIP_TOL_M * 1e3:g} mm)"
    )
    head = f"  {'case':<26} {'dt [ms]':>8} {'outcome':>9} {'NRMS vs dt/2':>13} {'slip [mm]':>10}"
    print(head + "  ok")
    for r in rows:
        slip = "-" if r["slip_change_m"] is None else f"{1e3 * r['slip_change_m']:.3g}"
        print(
            f"  {r['case']:<26} {r['dt_ms']:>8g} {r['outcome']:>9} {r['nrms_vs_half']:>13.3g} "
            f"{slip:>10}  {'yes' if r['converged'] else 'no'}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
