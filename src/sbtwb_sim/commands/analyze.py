"""``sbtwb analyze CONTROLLER``: closed-loop verdict, margins and the initial-tilt response."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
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
            "file; a controller of several measured inputs, such as tilt, tilt_rate and "
            "wheel_speed, is fed the plant's ideal measurements, u = R(s) y) and print: the "
            "verdict (stable / unstable / marginal; on-axis modes hidden "
            "from theta, such as the flywheel-speed drift, are reported and not judged), the "
            "closed-loop poles, the gain interval, phase and delay margins of the loop broken at "
            "the plant input (L = R P for a tilt-error controller) with the Nyquist count, and "
            "the response to an initial tilt (--theta0-deg, default 1 deg = pi/180 rad, "
            "controller at rest): peak |theta| (deg), overshoot, oscillations, 2 % "
            "settling time, peak |U|. "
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
        "--duration",
        type=float,
        default=5.0,
        metavar="S",
        help=f"response window [s] (5; at most {MAX_SAMPLES // 1000}, the response is held in "
        "memory; progress on stderr above 60)",
    )
    parser.set_defaults(run=_run)


def _check_response(theta0_deg: float, duration_s: float) -> None:
    """The initial tilt [deg] and the response's duration [s] of ``analyze``, checked."""
    if not math.isfinite(theta0_deg) or theta0_deg == 0.0:
        raise InputError("must be finite and non-zero", key="--theta0-deg", value=theta0_deg)
    if not math.isfinite(duration_s) or duration_s <= 0.0:
        raise InputError("must be positive", key="--duration", value=duration_s)
    if duration_s < RESPONSE_DT_S:
        raise InputError(
            f"must be at least {RESPONSE_DT_S:g} s (one sample)", key="--duration", value=duration_s
        )
    longest = MAX_SAMPLES * RESPONSE_DT_S
    if duration_s > longest:
        raise InputError(
            f"at most {longest:g} s ({MAX_SAMPLES} samples of {1e3 * RESPONSE_DT_S:g} ms, "
            "held in memory)",
            key="--duration",
            value=duration_s,
        )


def analyze_record(
    controller: str,
    params_file: str | None = None,
    theta0_deg: float = 1.0,
    duration_s: float = 5.0,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """Analyse a controller file on the plant; a JSON-ready record.

    The record's ``response`` holds the metrics in SI units (rad, s, V) as
    :meth:`~sbtwb_sim.analysis.response.Response.metrics` gives them; ``theta0_deg`` and
    ``peak_abs_tilt_deg`` repeat the tilt in degrees, the unit of ``--theta0-deg``.
    ``progress`` is called with the fraction of the response computed.
    """
    _check_response(theta0_deg, duration_s)  # before the numerical libraries load

    from ..analysis.summary import loop_summary
    from ..controllers import load_spec
    from ..plant import BikeParameters, linear_plant, load_parameters

    params = load_parameters(params_file) if params_file else BikeParameters()
    spec = load_spec(controller)
    plant = linear_plant(params)
    try:
        summary = loop_summary(
            plant,
            spec.system,
            theta0_rad=math.radians(theta0_deg),
            duration_s=duration_s,
            dt_s=RESPONSE_DT_S,
            progress=progress,
        )
    except InputError as exc:  # a loop the analysis cannot take: name the controller's file
        if exc.file is None:
            exc.file = str(spec.path)
            exc.args = (exc.one_line(),)
        raise
    return {
        "controller": spec.name,
        "file": str(spec.path),
        "params": params_file or "Table I (default)",
        "description": summary["description"],
        "verdict": summary["verdict"],
        "margins": summary["margins"],
        "theta0_deg": theta0_deg,
        "duration_s": duration_s,
        "peak_abs_tilt_deg": math.degrees(summary["response"]["peak_abs_tilt_rad"]),
        "response": summary["response"],
    }


WIDTH = 100
"""Longest line of the text output (lists and long explanations are wrapped)."""

MAX_SAMPLES = 1_000_000
"""Largest response of ``--duration``: 1e6 samples of 1 ms, i.e. 1000 s.

The response is held in memory, about ``(n + 4) * 8`` bytes per sample for a closed loop of n
states; a longer window would grow without bound.
"""

RESPONSE_DT_S = 1e-3
"""Sample step of the response [s] (exact at the samples)."""


def _wrap(head: str, text: str) -> list[str]:
    import textwrap

    return textwrap.wrap(
        text,
        width=WIDTH,
        initial_indent=head,
        subsequent_indent="    ",
        break_on_hyphens=False,
        break_long_words=False,
    )


def _gain(value: Any, unbounded: str) -> str:
    from ..formatting import fmt

    return unbounded if value is None else fmt(value)


def _text(rec: dict[str, Any]) -> str:
    from ..formatting import fmt, fmt_complex, fmt_count

    v, m, r = rec["verdict"], rec["margins"], rec["response"]
    label = str(v["label"])
    explanation = str(v["text"])
    if explanation.lower().startswith(label.lower() + ":"):
        explanation = explanation[len(label) + 1 :].strip()
    inputs = rec["description"].get("inputs")
    lines = [
        f"{rec['controller']} ({rec['description']['order']} states) on the plant "
        f"({rec['params']})",
        *(
            _wrap(
                "inputs: ",
                f"{', '.join(inputs)} (the plant's ideal measurements); the loop is broken at "
                "the plant input",
            )
            if inputs
            else []
        ),
        *_wrap(f"verdict: {label.upper()}: ", explanation),
        *_wrap(
            "closed-loop poles (judged): ",
            ", ".join(fmt_complex(p) for p in v["judged_poles"]),
        ),
    ]
    for h in v["axis_modes"]:
        kind = "hidden mode" if h["hidden"] else "on-axis mode"
        lines += _wrap(f"{kind} at {fmt_complex(h['pole'], 3)}: ", h["reason"])
    ny = m["nyquist"]
    lines += _wrap(
        "Nyquist: ",
        f"winding {fmt(ny['winding_ccw'], 4)} (ccw), open-loop RHP poles "
        f"{fmt_count(ny['open_loop_rhp_poles'])}, predicted unstable closed-loop poles "
        f"{fmt_count(ny['predicted_unstable'])}, by eigenvalues "
        f"{fmt_count(ny['eigenvalue_unstable'])}: "
        f"{'consistent' if ny['consistent'] else 'INCONSISTENT'}",
    )
    if m["defined"]:
        lower_db = "-inf" if m["gain_lower_db"] is None else fmt(m["gain_lower_db"], 3)
        upper_db = "inf" if m["gain_upper_db"] is None else fmt(m["gain_upper_db"], 3)
        lines.append(
            f"gain interval: k in ({_gain(m['gain_lower'], '0')}, "
            f"{_gain(m['gain_upper'], 'inf')})  [{lower_db} dB, {upper_db} dB]"
            + (" (checked on the eigenvalues)" if m["gain_interval_checked"] else "")
        )
        if m["phase_margin_deg"] is None:
            phase = "phase margin: none (no gain crossover)"
        else:
            phase = (
                f"phase margin: {fmt(m['phase_margin_deg'])} deg at "
                f"{fmt(m['phase_margin_omega'])} rad/s"
            )
        if m["delay_margin_s"] is None:
            delay = "delay margin: inf (no destabilising delay)"
        else:
            delay = (
                f"delay margin: {fmt(m['delay_margin_s'])} s at "
                f"{fmt(m['delay_margin_omega'])} rad/s"
            )
        lines.append(f"{phase}; {delay}")
        for c in m["gain_crossovers"]:
            lines.append(
                f"  gain crossover {fmt(c['omega'])} rad/s: phase margin "
                f"{fmt(c['phase_margin_deg'])} deg"
            )
    else:
        lines.append("margins: not defined (the nominal loop is not stable)")
    settling = r["settling_time_s"]
    lines += _wrap(
        f"response from theta0 = {fmt(rec['theta0_deg'])} deg: ",
        f"peak |theta| {fmt(rec['peak_abs_tilt_deg'])} deg, overshoot {fmt(r['overshoot'])}, "
        f"oscillations {fmt_count(r['oscillations'])} (zero crossings "
        f"{fmt_count(r['zero_crossings'])}, extrema {fmt_count(r['extrema'])}), settling (2 % of "
        f"theta0) "
        + ("never" if settling is None else f"{fmt(settling)} s")
        + f", peak |U| {fmt(r['peak_abs_voltage_v'])} V (window {fmt(rec['duration_s'])} s)",
    )
    return "\n".join(lines)


LONG_S = 60.0
"""Above this ``--duration`` [s], the response's progress is shown on stderr."""


def _long(duration_s: float) -> bool:
    """A window long enough for progress lines, and within the cap (else the error comes first)."""
    return LONG_S < duration_s <= MAX_SAMPLES * RESPONSE_DT_S


def _progress(duration_s: float) -> Callable[[float], None]:
    """Progress lines on stderr for a long response: its size, then every ~10 %."""
    samples = round(duration_s / RESPONSE_DT_S) + 1
    print(
        f"analyze: verdict, margins, then the response over {duration_s:g} s ({samples} samples)",
        file=sys.stderr,
        flush=True,
    )

    def report(fraction: float) -> None:
        print(f"  response: {100 * fraction:3.0f} %", file=sys.stderr, flush=True)

    return report


def _run(args: argparse.Namespace) -> int:
    from ..formatting import dumps

    rec = analyze_record(
        args.controller,
        args.params,
        args.theta0_deg,
        args.duration,
        progress=_progress(args.duration) if _long(args.duration) else None,
    )
    print(dumps(rec) if args.json else _text(rec))
    return 0
