"""The table of every controller: the paper's, the paper's computed, the designed and reduced.

One row per controller and anti-windup scheme (``"conditioning"``, the loop's default, and
``"none"``, the loop without anti-windup). Rows:

- **paper (printed)**: every ``controllers/paper_*.toml``.
- **paper (computed)**: ``reduction.reduce(controllers.load("paper_r15"), 4, method=M)`` for
  every method M of :data:`sbtwb_sim.reduction.METHODS` (named ``r15_M4``).
- **designed** and **designed, reduced**: every ``controllers/designed_*.toml``.

Columns, all measured with the project's loop (MuJoCo, 1 kHz Tustin, ideal sensors):

- ``capture_15v_deg``: capture angle at 15 V (:func:`sbtwb_sim.capture.capture_angle`) with
  a coarse resolution (:data:`RESOLUTION_DEG`, default 0.1 deg) and no monotonicity checks, to keep
  the table cheap: the true boundary lies in ``[angle, angle + resolution)``. Positive starts
  only: with the ideal sensor the loop is odd in theta, so the negative side is the same.
- ``capture_20a_deg``: the same with the driver's 20 A current limit.
- the run from 1 deg at 15 V (10 s): ``outcome``, ``max |U|`` [V], ``max |i|`` [A], max
  flywheel speed ``|phi_dot|`` [rad/s], energy drawn [J], settling time [s] (the loop's one
  settling criterion; blank when not balanced).
- gain (upper and lower, dB), phase (deg) and delay (s) margins of the linear loop broken at the
  plant input (:func:`sbtwb_sim.analysis.margins`, for any controller inputs). They do not
  depend on anti-windup.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from .. import controllers, loop
from ..analysis import margins
from ..capture import capture_angle, capture_config
from ..errors import ReductionError
from ..plant import linear_plant
from ..reduction import METHODS, reduce
from ..settings import DEFAULT_ANTI_WINDUP, SUPPLY_V
from ..workers import interruptible_pool

__all__ = [
    "ANTI_WINDUP_SCHEMES",
    "RESOLUTION_DEG",
    "TableRow",
    "build_table",
    "controller_by_name",
    "row_names",
    "table_markdown",
    "table_row",
]

RESOLUTION_DEG = 0.1
"""Capture-angle resolution of the table's bisections [deg]."""

ANTI_WINDUP_SCHEMES = (DEFAULT_ANTI_WINDUP, "none")
"""The schemes of the table: the loop's default and no anti-windup."""

CURRENT_LIMIT_A = 20.0
"""The driver's current limit of the ``capture_20a_deg`` column [A]."""

_COMPUTED_PREFIX = "r15_"


def row_names() -> list[tuple[str, str]]:
    """``(group, controller name)`` of every row, in table order."""
    names = controllers.available()
    out = [("paper (printed)", n) for n in names if n.startswith("paper_")]
    out += [("paper (computed)", f"{_COMPUTED_PREFIX}{m}4") for m in METHODS]
    designed = [n for n in names if n.startswith("designed_")]
    full = [n for n in designed if not any(n.startswith(d + "_") for d in designed)]
    out += [("designed", n) for n in full]
    out += [("designed, reduced", n) for n in designed if n not in full]
    return out


def controller_by_name(name: str) -> control.StateSpace:
    """A shipped controller, or ``r15_M4``: paper_r15 reduced to order 4 by method M."""
    if name.startswith(_COMPUTED_PREFIX) and name.endswith("4"):
        method = name[len(_COMPUTED_PREFIX) : -1]
        r = reduce(controllers.load("paper_r15"), 4, method=method)
        return control.ss(r.A, r.B, r.C, r.D, inputs=["tilt_error"], outputs=["voltage"])
    return controllers.load(name)


@dataclass
class TableRow:
    """One row of the table (see the module docstring for the columns)."""

    group: str
    controller: str
    anti_windup: str
    order: int
    inputs: str
    capture_15v_deg: float
    capture_20a_deg: float
    outcome_1deg: str
    max_abs_voltage_v: float
    max_abs_current_a: float
    max_abs_wheel_speed_rad_s: float
    energy_j: float
    settling_time_s: float | None
    gain_upper_db: float | None
    gain_lower_db: float | None
    phase_margin_deg: float | None
    delay_margin_s: float | None
    note: str = ""


def table_row(
    group: str, name: str, anti_windup: str, resolution_deg: float = RESOLUTION_DEG
) -> TableRow:
    """Measure one row (top-level, so a process pool can run it)."""
    try:
        ctrl = controller_by_name(name)
    except ReductionError as exc:  # e.g. an order that would split a complex pair
        nan = math.nan
        return TableRow(
            group,
            name,
            anti_windup,
            4,
            "tilt_error",
            nan,
            nan,
            "-",
            nan,
            nan,
            nan,
            nan,
            None,
            None,
            None,
            None,
            None,
            note=f"not computed: {exc.message}",
        )
    kw = dict(
        name=name,
        supply_v=SUPPLY_V,
        resolution_deg=resolution_deg,
        checks_below=0,
        checks_above=0,
        anti_windup=anti_windup,
        signs="positive",
    )
    cap = capture_angle(ctrl, **kw).capture_angle_deg  # type: ignore[arg-type]
    cap_i = capture_angle(ctrl, current_limit_a=CURRENT_LIMIT_A, **kw).capture_angle_deg  # type: ignore[arg-type]
    run = loop.simulate(
        capture_config(1.0, SUPPLY_V, 10.0, anti_windup=anti_windup), ctrl, name=name
    )
    m = margins(linear_plant(), ctrl).headline()
    return TableRow(
        group=group,
        controller=name,
        anti_windup=anti_windup,
        order=ctrl.nstates,
        inputs=", ".join(ctrl.input_labels) if ctrl.ninputs > 1 else str(ctrl.input_labels[0]),
        capture_15v_deg=float(cap),
        capture_20a_deg=float(cap_i),
        outcome_1deg=str(run.outcome),
        max_abs_voltage_v=float(run.max_abs_voltage_v),
        max_abs_current_a=float(np.max(np.abs(run.current_a))) if run.current_a.size else 0.0,
        max_abs_wheel_speed_rad_s=float(np.max(np.abs(run.wheel_speed_rad_s)))
        if run.wheel_speed_rad_s.size
        else 0.0,
        energy_j=float(run.energy_j),
        settling_time_s=run.settling_time_s,
        **m,  # type: ignore[arg-type]
    )


def build_table(
    *,
    jobs: int = 1,
    resolution_deg: float = RESOLUTION_DEG,
    names: Sequence[tuple[str, str]] | None = None,
    schemes: Sequence[str] = ANTI_WINDUP_SCHEMES,
    progress: Callable[[TableRow], None] | None = None,
) -> list[TableRow]:
    """Every row, in table order (``jobs`` > 1 runs them in a process pool)."""
    work = [(g, n, s) for g, n in (names or row_names()) for s in schemes]
    if jobs <= 1:
        rows = []
        for g, n, s in work:
            rows.append(table_row(g, n, s, resolution_deg))
            if progress is not None:
                progress(rows[-1])
        return rows
    with interruptible_pool(min(jobs, len(work))) as pool:
        futures = [pool.submit(table_row, g, n, s, resolution_deg) for g, n, s in work]
        rows = []
        for f in futures:
            rows.append(f.result())
            if progress is not None:
                progress(rows[-1])
    return rows


def _f(x: Any, fmt: str) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, fmt)


def table_markdown(rows: Sequence[TableRow], resolution_deg: float = RESOLUTION_DEG) -> str:
    """The table as Markdown, with a line on how it was measured."""
    lines = [
        f"| group | controller | order | anti-windup | capture {SUPPLY_V:g} V [deg] | capture 20 "
        "A [deg] | "
        f"1 deg at {SUPPLY_V:g} V | max abs U [V] | max abs i [A] | max abs phi_dot [rad/s] | "
        "energy [J] | "
        "settling [s] | GM up / low [dB] | PM [deg] | DM [s] | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.group} | {r.controller} | {r.order} | {r.anti_windup} | "
            f"{_f(r.capture_15v_deg, '.2f')} | {_f(r.capture_20a_deg, '.2f')} | {r.outcome_1deg} | "
            f"{_f(r.max_abs_voltage_v, '.2f')} | {_f(r.max_abs_current_a, '.1f')} | "
            f"{_f(r.max_abs_wheel_speed_rad_s, '.1f')} | {_f(r.energy_j, '.2f')} | "
            f"{_f(r.settling_time_s, '.2f')} | {_f(r.gain_upper_db, '.1f')} / "
            f"{_f(r.gain_lower_db, '.1f')} | {_f(r.phase_margin_deg, '.1f')} | "
            f"{_f(r.delay_margin_s, '.4f')} | {r.note} |"
        )
    lines += [
        "",
        f"Capture angles by bisection to {resolution_deg:g} deg without monotonicity checks "
        f"(`sbtwb_sim.design.table`); the 1 deg run is 10 s at {SUPPLY_V:g} V, ideal sensors; "
        "margins of "
        "the linear loop broken at the plant input (`analysis.margins`; '-' where undefined). "
        "`r15_M4` = `reduction.reduce(paper_r15, 4, method=M)`.",
    ]
    return "\n".join(lines)
