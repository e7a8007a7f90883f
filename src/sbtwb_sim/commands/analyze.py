"""``sbtwb analyze CONTROLLER``: closed-loop verdict, margins and the initial-tilt response."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..errors import InputError

ORDER = 25

__all__ = ["ORDER", "analyze_record", "register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``analyze`` subcommand."""
    parser = subparsers.add_parser(
        "analyze",
        help="closed-loop verdict, hidden modes, margins and tilt response of a controller",
        description=(
            "Close the loop u = R(s)(w - theta) around the linear plant (eq. 5, Table I or "
            "--params) with CONTROLLER (a name from controllers/ or a path to a controller "
            "file) and print: the verdict (stable / unstable / marginal; on-axis modes hidden "
            "from theta, such as the flywheel-speed drift, are reported and not judged), the "
            "closed-loop poles, the gain interval, phase and delay margins of L = R P with the "
            "Nyquist count, and the response to an initial tilt (default pi/180 rad, controller "
            "at rest): peak |theta|, overshoot, oscillations, 2 % settling time, peak |U|. "
            "Exit code 0 whatever the verdict, 2 for bad input."
        ),
    )
    parser.add_argument("controller", metavar="CONTROLLER", help="controller name or file path")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument(
        "--params", metavar="FILE", help="bicycle parameters (TOML, [bike] table; default Table I)"
    )
    parser.add_argument(
        "--theta0-deg", type=float, default=1.0, metavar="DEG", help="initial tilt [deg] (1)"
    )
    parser.add_argument(
        "--duration", type=float, default=5.0, metavar="S", help="response window [s] (5)"
    )
    parser.set_defaults(run=_run)


def analyze_record(
    controller: str,
    params_file: str | None = None,
    theta0_deg: float = 1.0,
    duration_s: float = 5.0,
) -> dict[str, Any]:
    """Analyse a controller file on the plant; a JSON-ready record."""
    from ..analysis import initial_tilt_response, margins, verdict
    from ..analysis.describe import describe
    from ..controllers import load_spec
    from ..plant import BikeParameters, linear_plant, load_parameters

    if not math.isfinite(theta0_deg) or theta0_deg == 0.0:
        raise InputError("must be finite and non-zero", key="--theta0-deg", value=theta0_deg)
    if not math.isfinite(duration_s) or duration_s <= 0.0:
        raise InputError("must be positive", key="--duration", value=duration_s)
    params = load_parameters(params_file) if params_file else BikeParameters()
    spec = load_spec(controller)
    plant = linear_plant(params)
    v = verdict(plant, spec.system)
    m = margins(plant, spec.system)
    r = initial_tilt_response(
        plant, spec.system, theta0_rad=math.radians(theta0_deg), duration_s=duration_s
    )
    return {
        "controller": spec.name,
        "file": str(spec.path),
        "params": params_file or "Table I (default)",
        "description": describe(spec.system).to_dict(),
        "verdict": v.to_dict(),
        "margins": m.to_dict(),
        "response": r.metrics(),
    }


def _text(rec: dict[str, Any]) -> str:
    from ..paper.report import fmt, fmt_complex

    v, m, r = rec["verdict"], rec["margins"], rec["response"]
    lines = [
        f"{rec['controller']} ({rec['description']['order']} states) on the plant "
        f"({rec['params']})",
        f"verdict: {v['label'].upper()}: {v['text']}",
        "closed-loop poles (judged): " + ", ".join(fmt_complex(p) for p in v["judged_poles"]),
    ]
    for h in v["axis_modes"]:
        kind = "hidden mode" if h["hidden"] else "on-axis mode"
        lines.append(f"{kind} at {fmt_complex(h['pole'], 3)}: {h['reason']}")
    ny = m["nyquist"]
    lines.append(
        f"Nyquist: winding {fmt(ny['winding_ccw'], 4)} (ccw), open-loop RHP poles "
        f"{ny['open_loop_rhp_poles']}, predicted unstable closed-loop poles "
        f"{fmt(ny['predicted_unstable'], 3)}, by eigenvalues {ny['eigenvalue_unstable']}: "
        f"{'consistent' if ny['consistent'] else 'INCONSISTENT'}"
    )
    if m["defined"]:
        lines.append(
            f"gain interval: k in ({fmt(m['gain_lower'])}, {fmt(m['gain_upper'])})  "
            f"[{fmt(m['gain_lower_db'], 3)} dB, {fmt(m['gain_upper_db'], 3)} dB]"
            + (" (checked on the eigenvalues)" if m["gain_interval_checked"] else "")
        )
        lines.append(
            f"phase margin: {fmt(m['phase_margin_deg'])} deg at {fmt(m['phase_margin_omega'])} "
            f"rad/s; delay margin: {fmt(m['delay_margin_s'])} s at "
            f"{fmt(m['delay_margin_omega'])} rad/s"
        )
        for c in m["gain_crossovers"]:
            lines.append(
                f"  gain crossover {fmt(c['omega'])} rad/s: phase margin "
                f"{fmt(c['phase_margin_deg'])} deg"
            )
    else:
        lines.append("margins: not defined (the nominal loop is not stable)")
    lines.append(
        f"response from theta0 = {fmt(r['theta0_rad'])} rad: peak |theta| "
        f"{fmt(r['peak_abs_tilt_rad'])} rad, overshoot {fmt(r['overshoot'])}, oscillations "
        f"{r['oscillations']} (zero crossings {r['zero_crossings']}, extrema {r['extrema']}), "
        f"settling (2 %) {fmt(r['settling_time_s'])} s, peak |U| {fmt(r['peak_abs_voltage_v'])} V"
    )
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from ._common import dumps

    rec = analyze_record(args.controller, args.params, args.theta0_deg, args.duration)
    print(dumps(rec) if args.json else _text(rec))
    return 0
