"""``sbtwb capture CONTROLLER``: the largest initial tilt the controller brings back to balanced."""

from __future__ import annotations

import argparse
import math
import sys

from ..errors import InputError

ORDER = 32

__all__ = ["ORDER", "parse_supply", "register"]


def parse_supply(text: str) -> float | None:
    """``--supply``: a positive number of volts, or ``unlimited``/``inf`` (None)."""
    if text.strip().lower() in ("unlimited", "inf", "+inf"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise InputError(
            "must be a number of volts or 'unlimited'", key="--supply", value=text
        ) from None
    if value == math.inf:
        return None
    if not (math.isfinite(value) and value > 0):
        raise InputError("must be positive (or 'unlimited')", key="--supply", value=text)
    return value


def _deg(angle: float | None) -> str:
    """An angle tried [deg], with the digits that tell it from its neighbours (0.1 mdeg).

    The text output and the progress lines print the angles tried with this one format, so the
    reported capture angle is one of the angles shown, not a rounding of it.
    """
    return "-" if angle is None else f"{angle:.4f}"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``capture`` subcommand."""
    parser = subparsers.add_parser(
        "capture",
        help="the capture angle: largest initial tilt the controller brings back to balanced",
        description=(
            "Find the capture angle of a controller on the MuJoCo bicycle: the largest initial "
            "tilt (bike and controller at rest, ideal sensor unless --sensor imu, 1 kHz Tustin "
            "loop, anti-windup 'conditioning' unless --anti-windup says otherwise) that ends "
            "'balanced' within 10 s, by bisection on [0, 29.95] deg (the 30 deg fall limit less "
            "the resolution) to 0.05 deg. The top of the bracket is tried first and reported if "
            "it is still captured; afterwards a few starts below the angle (which must balance) "
            "and above it (which must not) check that the captured starts form one interval. "
            "Only positive tilts are tried (the model is symmetric)."
        ),
    )
    parser.add_argument(
        "controller", metavar="CONTROLLER", help="a name from controllers/ or a controller file"
    )
    parser.add_argument(
        "--supply",
        default="15",
        metavar="V",
        help="supply limit in volts, or 'unlimited' (default 15, the paper's motor)",
    )
    from ._common import add_loop_options

    add_loop_options(parser)
    parser.add_argument(
        "--sensor",
        choices=("ideal", "imu"),
        default="ideal",
        help="the sensors of every trial: ideal (the true tilt, default) or imu (the IMU and "
        "encoder models with the defaults of the shipped scenarios, seed 0)",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print JSON {controller, supply_v, capture_angle_deg, ...} instead of text",
    )
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from .. import controllers
    from ..plant import BikeParameters
    from ..sim.capture import capture_angle
    from ._common import dumps, parse_current_limit

    supply = parse_supply(args.supply)
    limit = parse_current_limit(args.current_limit_a)
    anti_windup = args.anti_windup or "conditioning"
    params = BikeParameters(current_limit_a=limit)
    try:
        spec = controllers.load_spec(args.controller)
    except InputError as exc:
        if exc.file is not None:
            raise
        raise InputError(exc.message, key="CONTROLLER", value=args.controller) from None

    def progress(theta0: float, outcome: str) -> None:
        print(f"  theta0 = {_deg(theta0):>8} deg: {outcome}", file=sys.stderr, flush=True)

    supply_text = "unlimited" if supply is None else f"{supply:g} V"
    if limit is not None:
        supply_text += f", current limit {limit:g} A"
    supply_text += f", anti-windup {anti_windup}, {args.sensor} sensor"
    print(f"capture angle of {spec.name}, supply {supply_text}:", file=sys.stderr, flush=True)
    res = capture_angle(
        spec.system,
        name=spec.name,
        supply_v=supply,
        params=params,
        anti_windup=anti_windup,
        sensor=args.sensor,
        progress=progress,
    )
    if args.json:
        print(
            dumps(
                {
                    "controller": res.controller,
                    "supply_v": res.supply_v,
                    "current_limit_a": res.current_limit_a,
                    "anti_windup": res.anti_windup,
                    "sensor": res.sensor,
                    "capture_angle_deg": res.capture_angle_deg,
                    "first_failure_deg": res.first_failure_deg,
                    "resolution_deg": res.resolution_deg,
                    "bracket_deg": list(res.bracket_deg),
                    "duration_s": res.duration_s,
                    "top_captured": res.top_captured,
                    "monotonic": res.monotonic,
                    "violations": res.violations,
                    "trials": [list(t) for t in res.trials],
                }
            )
        )
        return 0
    if res.top_captured:
        print(
            f"{res.controller}: captured even at the bracket top, "
            f"{_deg(res.capture_angle_deg)} deg "
            f"(supply {supply_text}): the capture angle is at least that"
        )
    elif res.capture_angle_deg == 0.0:
        print(
            f"{res.controller}: captures nothing: not balanced from {res.resolution_deg:g} deg "
            f"(supply {supply_text})"
        )
    else:
        print(
            f"{res.controller}: capture angle {_deg(res.capture_angle_deg)} deg, the largest "
            f"start tried that balanced; {_deg(res.first_failure_deg)} deg, the smallest that "
            f"did not (supply {supply_text}; {len(res.trials)} runs of {res.duration_s:g} s)"
        )
    if res.violations:
        print("not monotonic: " + "; ".join(res.violations))
    return 0
