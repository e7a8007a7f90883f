"""``sbtwb paper``: analyse every printed and computed controller, check the claims, write it up.

Steps (one progress line each): the plant; the printed controllers; this project's reductions
of eq. (7) with every method at orders 3, 4, 5; Table II side by side; the DPP ranking; the
claims; the figures; ``report.md`` and ``results.json``.
"""

from __future__ import annotations

import datetime as _dt
import math
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import control
import numpy as np

from .. import __version__
from ..controllers import load_spec
from ..errors import ReductionError
from ..fileio import staged_folder, write_atomic
from ..formatting import dumps
from ..plant import BikeParameters, bike_or_default, linear_plant
from ..poles import STABLE, classify
from ..reduction import METHODS, decompose, reduce_detailed
from ..reduction.dpp import REAL_TOL, starting_form, truncate_keeping
from . import sensitivity
from .claims import check_claims
from .evaluate import Evaluation, evaluate
from .figures import bode_figure, response_figure
from .report import render_report
from .table2 import compare

__all__ = ["COMPUTED_ORDERS", "PRINTED", "build_results", "run_paper"]

PRINTED = {
    "paper_r15": ("full", 15, "eq. (7), 15th order (printed)"),
    "paper_dpp5": ("dpp", 5, "DPP 5 (printed)"),
    "paper_dpp4": ("dpp", 4, "DPP 4 (printed)"),
    "paper_dpp3": ("dpp", 3, "DPP 3 (printed)"),
    "paper_bt4": ("balanced", 4, "R_rb balancmr 4 (printed)"),
    "paper_schur4": ("schur", 4, "R_rc Schur 4 (printed)"),
}
"""The printed controllers: file name -> (method, order, label)."""

COMPUTED_ORDERS = (3, 4, 5)

VARIANTS = {
    "printed": {
        "full": "printed:paper_r15",
        "dpp5": "printed:paper_dpp5",
        "dpp4": "printed:paper_dpp4",
        "dpp3": "printed:paper_dpp3",
        "bt4": "printed:paper_bt4",
        "schur4": "printed:paper_schur4",
    },
    "computed": {
        "full": "printed:paper_r15",
        "dpp5": "dpp:5",
        "dpp4": "dpp:4",
        "dpp3": "dpp:3",
        "bt4": "balanced:4",
        "schur4": "schur:4",
        "hankel4": "hankel:4",
    },
    "computed-given": {
        "full": "printed:paper_r15",
        "dpp5": "dpp-given:5",
        "dpp4": "dpp-given:4",
        "dpp3": "dpp-given:3",
        "bt4": "balanced:4",
        "schur4": "schur:4",
        "hankel4": "hankel:4",
    },
}
"""Claim variants: the printed controllers; this project's reductions of eq. (7) (DPP's Step 2.1
on the stable part's controller-Hessenberg form, its default); and DPP with
``coordinates="given"``: Step 2.1's ``zgees`` on the stable part as Step 1 returns it for the
block lower-triangular cascade ``controllers.load`` builds (the caller's coordinates; the
balanced, Schur and Hankel reductions do not depend on them)."""


def _reduction_info(res: Any) -> dict[str, Any]:
    return {
        "n_unstable": res.n_unstable,
        "unstable_poles": list(np.asarray(res.unstable_poles, dtype=complex)),
        "stable_order_kept": res.stable_order_kept,
        "index_name": res.index_name,
        "indices": list(np.asarray(res.indices, dtype=float)),
        "index_poles": None
        if res.index_poles is None
        else list(np.asarray(res.index_poles, dtype=complex)),
    }


def _keep_poles(full: control.StateSpace, poles: np.ndarray) -> control.StateSpace | None:
    """DPP steps 2 and 4 with the stable poles the paper kept (a diagnostic, not a fit)."""
    dec = decompose(full)
    red = truncate_keeping(dec.stable, poles)
    Au, Bu, Cu = (np.asarray(getattr(dec.unstable, k), dtype=float) for k in "ABC")
    nr, nu = red.A.shape[0], Au.shape[0]
    A = np.zeros((nr + nu, nr + nu))
    A[:nr, :nr], A[nr:, nr:] = red.A, Au
    return control.ss(A, np.vstack([red.B, Bu]), np.hstack([red.C, Cu]), dec.D + red.D)


_Step = Callable[[str, float], None]
"""Records a step's wall-clock time: ``step(name, start)`` with ``start`` from perf_counter."""


def _plant_step(params: BikeParameters) -> tuple[control.StateSpace, dict[str, Any]]:
    """Eq. (5) from ``params`` and its record (parameters, A, B, poles, zeros)."""
    plant = linear_plant(params)
    plant_info = {
        "parameters": params.to_dict(),
        "A": np.asarray(plant.A),
        "B": np.asarray(plant.B),
        "poles": list(np.linalg.eigvals(plant.A)),
        "zeros": list(np.asarray(plant.zeros(), dtype=complex)),
    }
    return plant, plant_info


def _printed_step(plant: control.StateSpace) -> tuple[dict[str, Evaluation], dict[str, Any]]:
    """Every printed controller evaluated on ``plant``: the evaluations and the loaded specs."""
    evals: dict[str, Evaluation] = {}
    specs = {}
    for name, (method, order, label) in PRINTED.items():
        spec = load_spec(name)
        specs[name] = spec
        ev = evaluate(
            plant,
            spec.system,
            key=f"printed:{name}",
            label=label,
            kind="printed",
            method=method,
            order=order,
            source=spec.source,
        )
        evals[ev.key] = ev
    return evals, specs


_COMPUTED_RUNS: list[tuple[str, str, dict[str, Any]]] = [(m, m, {}) for m in METHODS] + [
    ("dpp-given", "dpp", {"coordinates": "given"})
]
"""The computed reductions: (key prefix, method, reduce options)."""


def _computed_evaluation(
    plant: control.StateSpace,
    full: control.StateSpace,
    run: tuple[str, str, dict[str, Any]],
    order: int,
) -> Evaluation:
    """One computed reduction of ``full`` evaluated on ``plant`` (``error`` set if it failed)."""
    name, method, options = run
    key = f"{name}:{order}"
    label = (
        f"{method} {order} (computed)"
        if name == method
        else f"{method} {order} (computed, coordinates given: the cascade's)"
    )
    try:
        res = reduce_detailed(full, order, method=method, **options)
    except (ReductionError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # ReductionError: the method cannot produce this order (reported as such); the
        # others: the method failed, which the report states instead of stopping
        reason = (
            exc.one_line()
            if isinstance(exc, ReductionError)
            else f"the reduction failed ({type(exc).__name__}: {exc})"
        )
        return evaluate(
            plant,
            None,
            key=key,
            label=label,
            kind="computed",
            method=method,
            order=order,
            error=reason,
        )
    extra = "".join(f", {k}={v!r}" for k, v in options.items())
    return evaluate(
        plant,
        res.system,
        key=key,
        label=label,
        kind="computed",
        method=method,
        order=order,
        reduction=_reduction_info(res),
        source=f"sbtwb_sim.reduction.reduce(paper_r15, {order}, method={method!r}{extra})",
    )


def _computed_step(
    plant: control.StateSpace, full: control.StateSpace, evals: dict[str, Evaluation]
) -> int:
    """Add every computed reduction's evaluation to ``evals``; return how many were produced."""
    produced = 0
    for run in _COMPUTED_RUNS:
        for order in COMPUTED_ORDERS:
            ev = _computed_evaluation(plant, full, run, order)
            evals[ev.key] = ev
            produced += ev.error is None
    return produced


_TABLE2_PAIRS = (
    ("paper_dpp5", "dpp:5"),
    ("paper_dpp4", "dpp:4"),
    ("paper_dpp3", "dpp:3"),
    ("paper_dpp5", "dpp-given:5"),
    ("paper_dpp4", "dpp-given:4"),
    ("paper_dpp3", "dpp-given:3"),
    ("paper_bt4", "balanced:4"),
    ("paper_schur4", "schur:4"),
)
"""Table II side by side: (printed controller, computed key)."""


def _table2_step(evals: dict[str, Evaluation], specs: dict[str, Any]) -> list[dict[str, Any]]:
    """Each printed reduced controller against its computed counterpart."""
    table = []
    for printed, key in _TABLE2_PAIRS:
        ev = evals[key]
        table.append(compare(specs[printed], ev.system, key, ev.error).to_dict())
    return table


def _analyse_controllers(
    plant: control.StateSpace, step: _Step, progress: Callable[[str], None]
) -> tuple[dict[str, Evaluation], dict[str, Any]]:
    """Steps 2 and 3: the printed controllers and this project's reductions of eq. (7)."""
    s = time.perf_counter()
    evals, specs = _printed_step(plant)
    step("printed", s)
    progress(f"[2/9] printed controllers: {len(PRINTED)} analysed (verdict, margins, response)")

    s = time.perf_counter()
    produced = _computed_step(plant, specs["paper_r15"].system, evals)
    step("computed", s)
    total = len(_COMPUTED_RUNS) * len(COMPUTED_ORDERS)
    progress(
        f"[3/9] computed reductions of eq. (7): {produced} of {total} produced "
        f"({', '.join(METHODS)}, dpp in the given coordinates, at orders "
        f"{', '.join(map(str, COMPUTED_ORDERS))})"
    )
    return evals, specs


def _sensitivity_step(
    full: control.StateSpace,
    plant: control.StateSpace,
    step: _Step,
    progress: Callable[[str], None],
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """Step 6: Step 3's starting orders, the dpp-front variant and the coordinate invariance."""
    s = time.perf_counter()
    start = sensitivity.start_order_study(full, plant, m=sensitivity.START_ORDERS)
    front = sensitivity.front_variant(full, plant)
    coords = sensitivity.coordinate_invariance(full, plant)
    step("sensitivity", s)
    progress(
        f"[6/9] Step 3 over {start['m']} starting orders, dpp-front and "
        f"{len(coords['seeds'])} orthogonal coordinates: {start['distinct_controllers']} distinct "
        f"reduced controllers, {start['mujoco_runs'] + coords.get('mujoco_runs', 0)} MuJoCo runs"
    )
    return start, front, coords


def _versions() -> dict[str, str]:
    """The versions of this package, Python, numpy and python-control."""
    return {
        "sbtwb_sim": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "control": control.__version__,
    }


def build_results(
    progress: Callable[[str], None] = print,
    params: BikeParameters | None = None,
) -> tuple[dict[str, Evaluation], dict[str, Any]]:
    """Analyse everything; return the evaluations and the JSON-ready results (no files)."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()

    def step(name: str, start: float) -> None:
        timings[name] = time.perf_counter() - start

    s = time.perf_counter()
    plant, plant_info = _plant_step(bike_or_default(params))
    step("plant", s)
    progress(
        "[1/9] plant: eq. (5) from Table I, poles "
        + ", ".join(
            f"{p.real:.4g}" for p in sorted(np.linalg.eigvals(plant.A), key=lambda z: z.real)
        )
    )

    evals, specs = _analyse_controllers(plant, step, progress)
    full = specs["paper_r15"].system

    s = time.perf_counter()
    table = _table2_step(evals, specs)
    step("table2", s)
    progress("[4/9] Table II side by side: coefficients, deviations, poles")

    s = time.perf_counter()
    ranking = _dpp_ranking(full, specs)
    step("ranking", s)
    progress(
        "[5/9] DPP dominance ranking of eq. (7)'s stable poles; the paper's choice re-truncated"
    )

    start, front, coords = _sensitivity_step(full, plant, step, progress)

    s = time.perf_counter()
    claims = check_claims(evals, VARIANTS)
    step("claims", s)
    n_rep = sum(1 for c in claims for v in c.variants if v["status"] == "reproduced")
    n_all = sum(len(c.variants) for c in claims)
    progress(f"[7/9] claims: {n_rep} of {n_all} claim checks reproduced")

    results = {
        "generated_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "versions": _versions(),
        "theta0_rad": evals["printed:paper_r15"].response.theta0_rad,  # type: ignore[union-attr]
        "plant": plant_info,
        "controllers": {k: e.to_dict() for k, e in evals.items()},
        "table2": table,
        "dpp_ranking": ranking,
        "step3_start_order": start,
        "front_variant": front,
        "coordinate_invariance": coords,
        "claims": [c.to_dict() for c in claims],
        "timings_s": timings,
        "analysis_time_s": time.perf_counter() - t0,
    }
    return evals, results


def _dpp_ranking(full: control.StateSpace, specs: dict[str, Any]) -> dict[str, Any]:
    """The DPP ranking of eq. (7)'s stable poles and the paper's kept poles within it."""
    dec = decompose(full)
    n_stable = dec.n_stable
    try:
        res = reduce_detailed(full, dec.n_unstable + n_stable, method="dpp")
    except ReductionError as exc:  # pragma: no cover - full order is always valid
        return {"error": exc.one_line()}
    poles = [] if res.index_poles is None else list(np.asarray(res.index_poles, dtype=complex))
    indices = list(np.asarray(res.indices, dtype=float))
    out: dict[str, Any] = {
        "index_name": res.index_name,
        "coordinates": "hessenberg",
        "start_poles": _start_poles(dec.stable, "hessenberg"),
        "ranking": [
            {"rank": i + 1, "pole": p, "index": x}
            for i, (p, x) in enumerate(zip(poles, indices, strict=False))
        ],
        "unstable_part": list(dec.unstable_poles),
        "paper_kept": {},
    }
    given = reduce_detailed(full, dec.n_unstable + n_stable, method="dpp", coordinates="given")
    gp = [] if given.index_poles is None else list(np.asarray(given.index_poles, dtype=complex))
    out["given_coordinates"] = {
        "start_poles": _start_poles(dec.stable, "given"),
        "ranking": [
            {"rank": i + 1, "pole": p, "index": float(x)}
            for i, (p, x) in enumerate(zip(gp, given.indices, strict=False))
        ],
    }
    for name, order in (("paper_dpp4", 4), ("paper_dpp5", 5)):
        printed = specs[name].printed_poles()
        labels, _ = classify(printed)
        kept_stable = [complex(p) for p, k in zip(printed, labels, strict=True) if k == STABLE]
        ranks = []
        for p in kept_stable:
            dist = [abs(p - q) / max(1.0, abs(q)) for q in poles]
            j = int(np.argmin(dist)) if dist else -1
            ranks.append(
                {
                    "printed_pole": p,
                    "nearest_ranked_pole": poles[j] if j >= 0 else None,
                    "rank": j + 1 if j >= 0 else None,
                    "rel_distance": dist[j] if j >= 0 else None,
                }
            )
        entry: dict[str, Any] = {"order": order, "stable_poles": ranks}
        targets = [r["nearest_ranked_pole"] for r in ranks if r["nearest_ranked_pole"] is not None]
        if targets:
            try:
                sys = _keep_poles(full, np.array([t for t in targets if t.imag >= 0]))
            except ReductionError as exc:
                sys, entry["retruncation_error"] = None, exc.one_line()
            if sys is not None:
                entry["retruncated"] = compare(
                    specs[name], sys, f"dpp-keep:{order}", None
                ).to_dict()
        out["paper_kept"][name] = entry
    return out


def _start_poles(stable: control.StateSpace, coordinates: str) -> list[complex]:
    """The diagonal ``zgees`` returns in Step 2.1 (Step 3's starting order)."""
    out = []
    for z in np.diag(starting_form(stable, coordinates)[3]):
        p = complex(z)
        out.append(complex(p.real, 0.0) if abs(p.imag) <= REAL_TOL * max(1.0, abs(p)) else p)
    return out


def run_paper(out: str | Path, progress: Callable[[str], None] = print) -> dict[str, Any]:
    """Write ``report.md``, ``results.json`` and the PNG figures into ``out``.

    The files are built in a temporary folder beside ``out`` and moved into it at the end
    (:func:`sbtwb_sim.fileio.staged_folder`): an interruption leaves no half-written folder.
    """
    start = time.perf_counter()
    with staged_folder(out, option="out") as stage:
        results = _write_paper(stage, progress, start)
    out_dir = Path(out)
    progress(
        f"[9/9] wrote {out_dir / 'report.md'} and {out_dir / 'results.json'} "
        f"({results['total_time_s']:.1f} s)"
    )
    return results


def _write_paper(out_dir: Path, progress: Callable[[str], None], start: float) -> dict[str, Any]:
    """Steps 1-7 and the files, written into ``out_dir`` (the staging folder)."""
    evals, results = build_results(progress)

    s = time.perf_counter()
    e = evals.__getitem__
    figs = {
        "fig5": (
            "fig5_orders_15_5_4.png",
            "Fig. 5: theta(t), 15th, 5th and 4th order",
            [
                e("printed:paper_r15"),
                e("printed:paper_dpp5"),
                e("printed:paper_dpp4"),
                e("dpp:5"),
                e("dpp:4"),
            ],
            1.5,
        ),
        "fig6": (
            "fig6_order_3.png",
            "Fig. 6: theta(t), 3rd order",
            [e("printed:paper_dpp3"), e("dpp:3")],
            5.0,
        ),
        "fig8": (
            "fig8_peer_methods_4.png",
            "Fig. 8: theta(t), 4th-order controllers of the peer methods",
            [e("printed:paper_bt4"), e("printed:paper_schur4")]
            + [ev for k, ev in evals.items() if k.endswith(":4") and not k.startswith("dpp")],
            5.0,
        ),
        "fig9": (
            "fig9_dpp_4.png",
            "Fig. 9: theta(t), DPP 4th order",
            [e("printed:paper_dpp4"), e("dpp:4")],
            1.5,
        ),
    }
    written = {}
    theta0_deg = math.degrees(float(results["theta0_rad"]))
    for key, (fname, title, curves, ylim) in figs.items():
        written[key] = response_figure(
            out_dir / fname, title, curves, ylim_deg=ylim * theta0_deg
        ).name
    full = e("printed:paper_r15")
    written["bode_printed"] = bode_figure(
        out_dir / "bode_printed.png",
        "Bode: eq. (7) against the printed reduced controllers",
        full,
        [ev for k, ev in evals.items() if k.startswith("printed:") and k != full.key],
    ).name
    written["bode_computed"] = bode_figure(
        out_dir / "bode_computed.png",
        "Bode: eq. (7) against this project's reductions (every method at 4, DPP at 3, 5)",
        full,
        [ev for k, ev in evals.items() if k.endswith(":4") and not k.startswith("printed")]
        + [e("dpp:5"), e("dpp:3")],
    ).name
    results["timings_s"]["figures"] = time.perf_counter() - s
    results["figures"] = written
    progress(f"[8/9] figures: {', '.join(written.values())}")

    results["total_time_s"] = time.perf_counter() - start
    report = render_report(results)
    write_atomic(out_dir / "results.json", dumps(results) + "\n")
    write_atomic(out_dir / "report.md", report)
    return results
