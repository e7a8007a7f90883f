"""The report of ``sbtwb validate``: the runs, the Markdown text and the JSON record.

:func:`run_validation` runs the comparisons of :mod:`sbtwb_sim.validation.linear` (ideal actuator
and the supply, with a PNG overlay per controller), optionally the wheels model against the hinge
(:mod:`sbtwb_sim.validation.wheels`), the capture angles at the supply and the table of every
controller (:mod:`sbtwb_sim.design.table`). :func:`report_markdown` and :func:`validation_data`
turn the result into ``report.md`` and ``validation.json``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from ..capture import CaptureResult
from ..controllers import available
from ..design.table import TableRow, build_table, table_markdown
from ..fileio import temp_path
from ..plant import BikeParameters
from ..settings import SUPPLY_V
from ..workers import interruptible_pool
from . import linear as validation
from .linear import Comparison
from .wheels import WHEELS_NRMS_TARGET, WheelsHingeComparison, compare_wheels_hinge, wheels_config

__all__ = [
    "VALIDATION_SUPPLY_V",
    "ValidationRun",
    "failing_controllers",
    "report_markdown",
    "run_validation",
    "validation_data",
]

VALIDATION_SUPPLY_V = SUPPLY_V
"""The supply of the limited comparisons and of the capture angles [V]."""


@dataclass
class ValidationRun:
    """Everything ``sbtwb validate`` measured.

    Attributes
    ----------
    anti_windup : str
        The loop's anti-windup scheme.
    current_limit_a : float or None
        The driver's current limit [A].
    comparisons : list of (Comparison, Comparison)
        Per validation controller: the ideal-actuator and the supply-limited comparison.
    figures : dict
        Controller name: the PNG file name (relative to the output folder).
    wheels : list of WheelsHingeComparison
        The wheels model against the hinge (empty unless asked for).
    captures : list of CaptureResult
        The capture angles at :data:`VALIDATION_SUPPLY_V`.
    table : list of TableRow
        The table of every controller.
    wall_s : float
        Wall time of the whole run [s].
    """

    anti_windup: str
    current_limit_a: float | None
    comparisons: list[tuple[Comparison, Comparison]] = field(default_factory=list)
    figures: dict[str, str] = field(default_factory=dict)
    wheels: list[WheelsHingeComparison] = field(default_factory=list)
    captures: list[CaptureResult] = field(default_factory=list)
    table: list[TableRow] = field(default_factory=list)
    wall_s: float = 0.0


def _pct(x: float) -> str:
    return "inf" if not math.isfinite(x) else f"{100 * x:.3f} %"


def _sci(x: float) -> str:
    return "inf" if not math.isfinite(x) else f"{x:.2e}"


def _comparisons(
    run: ValidationRun, params: BikeParameters, out: Path, progress: Callable[[str], None]
) -> None:
    """The ideal and the supply-limited comparison of every validation controller, with PNGs."""
    for name in validation.VALIDATION_CONTROLLERS:
        system = validation.validation_controller(name)
        ideal = validation.compare(
            name,
            system,
            config=validation.paper_config(None, run.anti_windup, run.current_limit_a),
            params=params,
        )
        limited = validation.compare(
            name,
            system,
            config=validation.paper_config(
                VALIDATION_SUPPLY_V, run.anti_windup, run.current_limit_a
            ),
            params=params,
        )
        progress(
            f"{name}: unlimited {ideal.outcome}, NRMS vs discrete loop "
            f"{_sci(ideal.nrms_discrete)} ({'pass' if ideal.passes else 'FAIL'}), vs continuous "
            f"{_pct(ideal.nrms_continuous)}; {SUPPLY_V:g} V {limited.outcome}, vs continuous "
            f"{_pct(limited.nrms_continuous)}"
        )
        fig = f"tilt_{name}.png"
        with temp_path(out / fig, suffix=".png") as tmp:
            validation.plot_comparison(ideal, limited, str(tmp), title=f"{name}: theta0 = 1 deg")
        run.figures[name] = fig
        run.comparisons.append((ideal, limited))


def _wheels(run: ValidationRun, params: BikeParameters, progress: Callable[[str], None]) -> None:
    """Every validation controller on the wheels model against the hinge."""
    base = wheels_config()
    wheels_cfg = replace(
        base,
        loop=replace(base.loop, anti_windup=run.anti_windup, current_limit_a=run.current_limit_a),
    )
    for name in validation.VALIDATION_CONTROLLERS:
        system = validation.validation_controller(name)
        row = compare_wheels_hinge(name, system, config=wheels_cfg, params=params)
        progress(f"{name}: wheels vs hinge at {SUPPLY_V:g} V, NRMS {_pct(row.nrms)}")
        run.wheels.append(row)


def _captures(run: ValidationRun, jobs: int, progress: Callable[[str], None]) -> None:
    """The capture angle of every controller at the supply, in ``jobs`` processes."""
    names = [*available(), validation.PROJECT_BT4]
    progress(f"capture angles at {SUPPLY_V:g} V of {len(names)} controllers ...")

    def done(cap: Any) -> None:
        progress(
            f"{cap.controller}: capture angle {cap.capture_angle_deg:.3f} deg at {SUPPLY_V:g} V"
        )
        run.captures.append(cap)

    args = (VALIDATION_SUPPLY_V, run.anti_windup, run.current_limit_a)
    if jobs == 1:
        for n in names:
            done(validation.capture_at(n, *args))
    else:
        with interruptible_pool(min(jobs, len(names))) as pool:
            futures = [pool.submit(validation.capture_at, n, *args) for n in names]
            for fut in futures:
                done(fut.result())


def _table(jobs: int, progress: Callable[[str], None]) -> list[TableRow]:
    """The table of every controller (:mod:`sbtwb_sim.design.table`), with progress."""
    progress("table of every controller (two schemes each) ...")

    def row_done(row: Any) -> None:
        progress(
            f"  {row.controller} ({row.anti_windup}): capture {row.capture_15v_deg:.2f} deg at "
            f"{SUPPLY_V:g} V, {row.capture_20a_deg:.2f} deg at 20 A, 1 deg: {row.outcome_1deg}"
        )

    return build_table(jobs=jobs, progress=row_done)


def validation_steps(wheels: bool) -> int:
    """How many steps :func:`run_validation` reports (one progress line each), for a progress
    bar: the comparisons, the wheels rows (``wheels``), the capture angles and the table rows;
    the lines that announce a stage (ending in ``...``) are not steps."""
    from ..design.table import ANTI_WINDUP_SCHEMES, row_names

    per_model = len(validation.VALIDATION_CONTROLLERS)
    captures = len(available()) + 1
    return per_model * (2 if wheels else 1) + captures + len(row_names()) * len(ANTI_WINDUP_SCHEMES)


def run_validation(
    out: Path,
    *,
    anti_windup: str,
    current_limit_a: float | None,
    jobs: int,
    wheels: bool,
    progress: Callable[[str], None],
) -> ValidationRun:
    """Run everything ``sbtwb validate`` reports; the PNG overlays are written into ``out``.

    Parameters
    ----------
    out : Path
        The output folder (the figures go there).
    anti_windup : str
        The loop's anti-windup scheme.
    current_limit_a : float or None
        The driver's current limit [A].
    jobs : int
        Processes for the capture-angle searches and the table (1: this process).
    wheels : bool
        Also compare the wheels model with the hinge.
    progress : callable
        Called with one line of text per step.
    """
    run = ValidationRun(anti_windup, current_limit_a)
    params = BikeParameters()
    start = time.perf_counter()
    _comparisons(run, params, out, progress)
    if wheels:
        _wheels(run, params, progress)
    _captures(run, jobs, progress)
    run.table = _table(jobs, progress)
    run.wall_s = time.perf_counter() - start
    return run


def failing_controllers(run: ValidationRun) -> list[str]:
    """The controllers whose ideal-actuator run fails the discrete-loop check."""
    return [c[0].controller for c in run.comparisons if not c[0].passes]


def _wheels_section(rows: list[WheelsHingeComparison]) -> list[str]:
    """The report's section on the wheels model against the hinge model."""
    lines = [
        "",
        "## The bicycle on its wheels against the hinge model",
        "",
        f"`scenarios/initial_tilt_15v.toml` (1 deg, {SUPPLY_V:g} V, default anti-windup, ideal "
        "sensor) on "
        "`models/sbtwb.xml` and on `models/sbtwb_wheels.xml` (free frame on two wheels on a "
        "floor, 20 mm tyre crown, mu 0.8): NRMS of theta, wheels against hinge, normalised by "
        f"the hinge run's peak; target <= {100 * WHEELS_NRMS_TARGET:g} % (issue 12).",
        "",
        "| controller | hinge outcome | wheels outcome | NRMS | within 2 % | settling hinge / "
        "wheels [s] |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        settle = " / ".join(
            "-" if x is None else f"{x:.3f}" for x in (r.hinge_settling_s, r.wheels_settling_s)
        )
        lines.append(
            f"| {r.controller} | {r.hinge_outcome} | {r.wheels_outcome} | {_pct(r.nrms)} | "
            f"{'yes' if r.passes else '**no**'} | {settle} |"
        )
    return lines


def _intro() -> list[str]:
    """The title, how the runs are made and what NRMS means."""
    return [
        "# MuJoCo against the linear model",
        "",
        "Generated by `sbtwb validate`. Each controller runs in MuJoCo exactly as "
        "`scenarios/paper_initial_tilt.toml` says (theta0 = 1 deg, bike and controller at rest, "
        "ideal sensor, controller discretised by Tustin at 1 kHz, 0.5 ms physics) and is compared "
        "with two linear predictions on its samples: the **discrete-time linear loop** (the "
        "plant of eq. (5) by zero-order hold at the loop rate, the same discretised controller, "
        "the same delay; `sbtwb_sim.validation.linear.discrete_loop_response`), which MuJoCo must "
        "reproduce, and the LTI closed loop of eq. (5) with the **continuous** controller "
        "(`sbtwb_sim.analysis.initial_tilt_response`, exact at the 1 ms samples), the paper's "
        "model.",
        "",
        "NRMS = RMS(theta_MuJoCo - theta_linear) / max|theta_linear| over 5 s. The check is "
        f"NRMS against the discrete loop <= {validation.DISCRETE_NRMS_TARGET:g} (a whole extra "
        "sample of delay gives ~4e-3, I1 off by 10 % ~6e-3); against the continuous model the "
        f"NRMS is reported with the former {100 * validation.CONTINUOUS_NRMS_REFERENCE:g} % "
        "figure, which those faults do not leave. `project_bt4` is "
        '`reduction.reduce(controllers.load("paper_r15"), 4, method="balanced")`.',
    ]


def _ideal_section(comparisons: list[tuple[Comparison, Comparison]]) -> list[str]:
    """The ideal-actuator table: the check against the discrete loop."""
    lines = [
        "",
        "## Ideal actuator (unlimited U): the paper's setting",
        "",
        "| controller | MuJoCo outcome | NRMS vs discrete loop | "
        f"check (<= {validation.DISCRETE_NRMS_TARGET:g}) | NRMS vs continuous | within 1 % | "
        "max abs theta linear / MuJoCo [deg] | "
        "max abs U linear / MuJoCo [V] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for ideal, _ in comparisons:
        lines.append(
            f"| {ideal.controller} | {ideal.outcome} | {_sci(ideal.nrms_discrete)} | "
            f"{'pass' if ideal.passes else '**FAIL**'} | {_pct(ideal.nrms_continuous)} | "
            f"{'yes' if ideal.within_continuous_reference else 'no'} | "
            f"{ideal.linear_peak_tilt_deg:.4f} / "
            f"{ideal.sim_peak_tilt_deg:.4f} | {ideal.linear_peak_voltage_v:.1f} / "
            f"{ideal.sim_peak_voltage_v:.1f} |"
        )
    return lines


def _supply_section(comparisons: list[tuple[Comparison, Comparison]]) -> list[str]:
    """The supply-limited table (not checked)."""
    lines = [
        "",
        f"## The {SUPPLY_V:g} V supply",
        "",
        f"The same runs with U clipped to +-{SUPPLY_V:g} V (`scenarios/initial_tilt_15v.toml`), "
        "against the "
        "same (unlimited) linear predictions. The linear models know no limit, so these NRMS "
        "values say how far the supply limit moves the response; they are not checked.",
        "",
        "| controller | MuJoCo outcome | NRMS vs discrete loop | NRMS vs continuous | "
        "max abs theta [deg] | max abs U [V] | samples saturated |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, lim in comparisons:
        lines.append(
            f"| {lim.controller} | {lim.outcome} | {_sci(lim.nrms_discrete)} | "
            f"{_pct(lim.nrms_continuous)} | "
            f"{lim.sim_peak_tilt_deg:.4f} | {lim.sim_peak_voltage_v:.2f} | "
            f"{100 * lim.saturated_fraction:.1f} % |"
        )
    return lines


def _capture_section(captures: list[CaptureResult]) -> list[str]:
    """The capture angles at the supply."""
    lines = [
        "",
        f"## Capture angles at {SUPPLY_V:g} V",
        "",
        f"The largest initial tilt that ends `balanced` (10 s runs, ideal sensor, {SUPPLY_V:g} V "
        "supply), by "
        "bisection on [0, 29.95] deg to 0.05 deg (`sbtwb capture`; method in "
        "`sbtwb_sim.capture`). The true boundary lies between the capture angle and the "
        "first failure.",
        "",
        "| controller | capture angle [deg] | first failure [deg] | runs | monotonic | note |",
        "|---|---|---|---|---|---|",
    ]
    for cap in captures:
        note = []
        if cap.top_captured:
            note.append("bracket top still captured")
        if cap.capture_angle_deg == 0.0:
            note.append(f"not balanced even from {cap.resolution_deg:g} deg")
        note += cap.violations
        failure = "-" if cap.first_failure_deg is None else f"{cap.first_failure_deg:.3f}"
        lines.append(
            f"| {cap.controller} | {cap.capture_angle_deg:.3f} | {failure} | {len(cap.trials)} | "
            f"{'yes' if cap.monotonic else '**no**'} | {'; '.join(note)} |"
        )
    return lines


def _findings(run: ValidationRun) -> list[str]:
    """What this shows: the worst NRMS, who falls at the supply, the range of capture angles."""
    comparisons, captures = run.comparisons, run.captures
    lines = ["", "## What this shows", ""]
    worst = max(comparisons, key=lambda c: c[0].nrms_discrete)[0]
    worst_c = max(comparisons, key=lambda c: c[0].nrms_continuous)[0]
    failing = failing_controllers(run)
    lines.append(
        f"- Ideal actuator: against the discrete-time linear loop the largest NRMS is "
        f"{_sci(worst.nrms_discrete)} ({worst.controller}); "
        + (
            f"every controller passes the {validation.DISCRETE_NRMS_TARGET:g} check."
            if not failing
            else f"**the check fails for: {', '.join(failing)}**."
        )
        + f" Against the continuous model the largest is {_pct(worst_c.nrms_continuous)} "
        f"({worst_c.controller})."
    )
    fell = [c[1].controller for c in comparisons if c[1].outcome in ("fell", "diverged")]
    lines.append(
        f"- {SUPPLY_V:g} V supply: {len(fell)} of {len(comparisons)} controllers lose the bike "
        "from 1 deg" + (f" ({', '.join(fell)})" if fell else "") + "; the linear loops ask up to "
        f"{max(c[0].linear_peak_voltage_v for c in comparisons):.0f} V at t = 0. The paper's "
        "simulations assume an unlimited voltage."
    )
    captured = [c for c in captures if c.capture_angle_deg > 0]
    nothing = [c.controller for c in captures if c.capture_angle_deg == 0]
    if captured:
        lo = min(c.capture_angle_deg for c in captured)
        hi = max(c.capture_angle_deg for c in captured)
        text = (
            f"- Capture angles at {SUPPLY_V:g} V: {lo:.3f} to {hi:.3f} deg for the {len(captured)} "
            "controllers that capture anything"
        )
        if nothing:
            text += f"; {', '.join(nothing)} capture nothing (not balanced from 0.05 deg)"
        lines.append(text + ".")
    return lines


def report_markdown(run: ValidationRun, loop_line: str = "") -> str:
    """``report.md``; ``loop_line``, when given, is a paragraph on the loop's settings put
    before the first table."""
    lines = _intro()
    if loop_line:
        lines += ["", loop_line]
    lines += _ideal_section(run.comparisons)
    lines += _supply_section(run.comparisons)
    lines += _capture_section(run.captures)
    if run.wheels:
        lines += _wheels_section(run.wheels)
    lines += _findings(run)
    lines += ["", "## Figures", ""]
    for name, fig in run.figures.items():
        lines += [f"### {name}", "", f"![{name}]({fig})", ""]
    lines += [f"Wall time of the whole report: {run.wall_s:.1f} s.", ""]
    report = "\n".join(lines)
    return (
        report.rstrip("\n")
        + "\n\n"
        + "\n".join(["## Every controller", "", table_markdown(run.table), ""])
    )


def validation_data(run: ValidationRun) -> dict[str, Any]:
    """``validation.json``: the targets, every comparison, capture and table row."""
    data: dict[str, Any] = {
        "nrms_discrete_target": validation.DISCRETE_NRMS_TARGET,
        "nrms_continuous_reference": validation.CONTINUOUS_NRMS_REFERENCE,
        "anti_windup": run.anti_windup,
        "current_limit_a": run.current_limit_a,
        "unlimited": [c[0].summary() for c in run.comparisons],
        "supply_15v": [c[1].summary() for c in run.comparisons],
        "capture_15v": [
            {
                "controller": c.controller,
                "supply_v": c.supply_v,
                "capture_angle_deg": c.capture_angle_deg,
                "first_failure_deg": c.first_failure_deg,
                "top_captured": c.top_captured,
                "monotonic": c.monotonic,
                "violations": c.violations,
                "runs": len(c.trials),
            }
            for c in run.captures
        ],
        "controllers_table": [row.__dict__ for row in run.table],
        "wall_s": run.wall_s,
    }
    if run.wheels:
        data["wheels_vs_hinge"] = {
            "nrms_target": WHEELS_NRMS_TARGET,
            "runs": [{**asdict(r), "passes": r.passes} for r in run.wheels],
        }
    return data
