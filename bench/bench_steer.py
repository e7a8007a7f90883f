"""The Whipple bicycle in MuJoCo: convergence of its lean-steer eigenvalues, and its cost.

Run: ``python bench/bench_steer.py [--quick] [--json]``. Measurements (``docs/steer.md`` reports
them):

1. **Convergence of the linearisation against the contact settings.** For each setting of
   :class:`~sbtwb_sim.physics.steer_build.SteerContact` (one field varied from the defaults at a
   time, and the time step with the contact time constant at MuJoCo's safe 2 dt), the largest
   error ``|dl| / max(|l|, 1 1/s)`` of MuJoCo's four lean-steer eigenvalues
   (:func:`sbtwb_sim.validation.steer.mujoco_eigenvalues`) against the benchmark's
   (:func:`sbtwb_sim.bicycle.benchmark.eigenvalues`) over 0, 0.5, ..., 10 m/s, the speed where
   it is largest, and the two discarded (tyre creep) eigenvalues at 10 m/s.
2. **The discrete-time cross-check.** ``mujoco.mjd_transitionFD`` (the integrator's one-step
   map, full state; MuJoCo offers it for every integrator but RK4) at 2, 5 and 8 m/s for Euler,
   implicitfast and implicit: the continuous-time eigenvalues ``log(mu) / dt`` nearest to the
   benchmark's, and their error.
3. **Nonlinear runs against the time step:** 3 s of coasting at 5 m/s from 0.5 deg
   (:func:`sbtwb_sim.validation.steer_runs.coast`), the NRMS of the lean against the benchmark's
   linear solution and the largest tyre slip.
4. **Cost:** wall time of one simulated second of bare ``mj_step`` of the Whipple model (its
   default step) and of the wheels model (its default step), in the same run; and of the loop
   (``simulate``) on the ``wheels`` and ``steer`` kinds, the same riding scenario, side by side.

Progress goes to stderr, the tables to stdout (markdown, or JSON with ``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, replace

import mujoco
import numpy as np

from sbtwb_sim.bicycle.benchmark import eigenvalues, load_bicycle
from sbtwb_sim.physics.steer_build import SteerContact, SteerIndex, steer_spec
from sbtwb_sim.physics.steer_pose import settle_rolling
from sbtwb_sim.physics.wheels_build import load_wheels_model
from sbtwb_sim.validation.steer import linearise_lean_steer, relative_errors
from sbtwb_sim.validation.steer_runs import coast

BIKE = load_bicycle()
BASE = SteerContact()


def _settings(quick: bool) -> list[tuple[str, SteerContact]]:
    """(label, contact) of every row of the convergence table."""
    rows = [("defaults", BASE)]
    steps = (2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4) + (() if quick else (6.25e-5,))
    rows += [
        (f"dt {dt * 1e3:g} ms, tc 2 dt", replace(BASE, timestep_s=dt, timeconst_s=2 * dt))
        for dt in steps
    ]
    rows += [
        (f"dt {dt * 1e3:g} ms, tc 1 ms", replace(BASE, timestep_s=dt, timeconst_s=1e-3))
        for dt in (5e-4, 2.5e-4, 1.25e-4)
    ]
    variants = {
        "solver": ("CG", "PGS"),
        "impratio": (1.0, 10.0, 1000.0),
        "friction": (0.5, 1.0, 10.0),
        "noslip_iterations": (0, 3),
        "impedance": (0.9, 0.95),
        "dampratio": (0.5, 2.0),
        "tyre_half_width_m": (0.02, 0.01, 0.002),
    }
    for field, values in variants.items():
        rows += [(f"{field} {v}", replace(BASE, **{field: v})) for v in values]
    return rows


def _sweep(contact: SteerContact, speeds: np.ndarray) -> dict:
    worst, at = 0.0, 0.0
    for v in speeds:
        lin = linearise_lean_steer(BIKE, float(v), contact)
        err = float(relative_errors(lin.lean_steer, eigenvalues(BIKE, float(v))).max())
        if err > worst:
            worst, at = err, float(v)
    return {
        "max_error": worst,
        "at_speed_m_s": at,
        "creep_at_top_speed": [float(x.real) for x in lin.eigenvalues[4:]],
    }


def _transition(contact: SteerContact, v: float) -> np.ndarray:
    """The four continuous-time eigenvalues of the one-step map nearest to the benchmark's."""
    model = steer_spec(BIKE, contact).compile()
    data = mujoco.MjData(model)
    index = SteerIndex(model)
    settle_rolling(model, data, index, BIKE, v)
    n = 2 * model.nv + model.na
    a = np.zeros((n, n))
    mujoco.mjd_transitionFD(model, data, 1e-7, True, a, None, None, None)
    mu = np.linalg.eigvals(a).astype(complex)
    lam = np.log(mu[np.abs(mu) > 1e-12]) / model.opt.timestep
    ref = eigenvalues(BIKE, v)
    return np.array([lam[np.argmin(np.abs(lam - r))] for r in ref])


def _transition_rows() -> list[dict]:
    rows = []
    for integrator in ("Euler", "implicitfast", "implicit"):
        for v in (2.0, 5.0, 8.0):
            got = _transition(replace(BASE, integrator=integrator), v)
            err = relative_errors(got, eigenvalues(BIKE, v))
            rows.append({"integrator": integrator, "speed_m_s": v, "max_error": float(err.max())})
            print(f"transition {integrator} {v}: {err.max():.2e}", file=sys.stderr)
    return rows


def _linear_lean(v: float, t: np.ndarray, lean0: float) -> np.ndarray:
    from sbtwb_sim.bicycle.benchmark import state_matrix

    vals, vecs = np.linalg.eig(state_matrix(BIKE, v))
    coef = np.linalg.solve(vecs, np.array([lean0, 0.0, 0.0, 0.0]))
    return (vecs[0] * coef * np.exp(np.outer(t, vals))).sum(axis=1).real


def _run_rows(quick: bool) -> list[dict]:
    rows = []
    for dt in (1e-3, 5e-4, 2.5e-4) + (() if quick else (1.25e-4,)):
        run = coast(
            BIKE, 5.0, duration_s=3.0, contact=replace(BASE, timestep_s=dt, timeconst_s=2 * dt)
        )
        ref = _linear_lean(5.0, run.time_s, math.radians(0.5))
        nrms = float(np.sqrt(np.mean((run.lean_rad - ref) ** 2)) / np.abs(ref).max())
        rows.append(
            {"timestep_ms": dt * 1e3, "lean_nrms": nrms, "max_slip_m_s": float(run.slip_m_s.max())}
        )
        print(f"coast dt {dt}: nrms {nrms:.2e}", file=sys.stderr)
    return rows


def _cost(seconds: float = 1.0) -> dict:
    out = {}
    steer = steer_spec(BIKE).compile()
    sd = mujoco.MjData(steer)
    settle_rolling(steer, sd, SteerIndex(steer), BIKE, 5.0)
    wheels = load_wheels_model()
    wd = mujoco.MjData(wheels)
    mujoco.mj_forward(wheels, wd)
    for name, m, d in (("steer", steer, sd), ("wheels", wheels, wd)):
        n = round(seconds / m.opt.timestep)
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, n)
        wall = time.perf_counter() - t0
        out[name] = {"timestep_ms": m.opt.timestep * 1e3, "wall_s_per_simulated_s": wall / seconds}
    out["ratio_steer_over_wheels"] = (
        out["steer"]["wall_s_per_simulated_s"] / out["wheels"]["wall_s_per_simulated_s"]
    )
    return out


def _loop_cost(seconds: float = 2.0) -> dict:
    """Wall time per simulated second of the loop (``simulate``) on the wheels and the steer
    kinds: ``ride_straight_3ms`` (paper_dpp4), the same run on each kind, best of three."""
    from sbtwb_sim import controllers
    from sbtwb_sim.loop import simulate
    from sbtwb_sim.sim.scenario import load_scenario

    base = replace(load_scenario("ride_straight_3ms").config, duration_s=seconds)
    ctrl = controllers.load("paper_dpp4")
    out = {}
    for model in ("wheels", "steer", "wheels", "steer", "wheels", "steer"):
        cfg = replace(base, loop=replace(base.loop, model=model))
        t0 = time.perf_counter()
        simulate(cfg, ctrl, name="paper_dpp4")
        wall = (time.perf_counter() - t0) / seconds
        out[model] = min(out.get(model, math.inf), wall)
    out["ratio_steer_over_wheels"] = out["steer"] / out["wheels"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rows and speeds")
    parser.add_argument("--json", action="store_true", help="JSON instead of markdown")
    args = parser.parse_args()
    speeds = np.arange(0.0, 10.0 + 1e-9, 2.0 if args.quick else 0.5)
    table = []
    for label, contact in _settings(args.quick):
        row = {"setting": label, **_sweep(contact, speeds)}
        table.append(row)
        print(f"{label}: {row['max_error']:.3e} at {row['at_speed_m_s']} m/s", file=sys.stderr)
    report = {
        "defaults": asdict(BASE),
        "convergence": table,
        "transition": _transition_rows(),
        "coast_5_m_s": _run_rows(args.quick),
        "cost": _cost(),
        "loop_cost": _loop_cost(),
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(
        "| setting | max error | at [m/s] | creep eigenvalues at 10 m/s [1/s] |\n|---|---|---|---|"
    )
    for r in table:
        creep = ", ".join(f"{x:.0f}" for x in r["creep_at_top_speed"])
        print(
            f"| {r['setting']} | {100 * r['max_error']:.3f} % | {r['at_speed_m_s']:g} | {creep} |"
        )
    print("\n| integrator | speed [m/s] | max error |\n|---|---|---|")
    for r in report["transition"]:
        print(f"| {r['integrator']} | {r['speed_m_s']:g} | {100 * r['max_error']:.3f} % |")
    print("\n| timestep [ms] | lean NRMS vs linear | max slip [m/s] |\n|---|---|---|")
    for r in report["coast_5_m_s"]:
        print(f"| {r['timestep_ms']:g} | {100 * r['lean_nrms']:.3f} % | {r['max_slip_m_s']:.2e} |")
    print("\n" + json.dumps(report["cost"]))
    print(json.dumps(report["loop_cost"]))


if __name__ == "__main__":
    main()
