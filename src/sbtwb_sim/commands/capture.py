"""``sbtwb capture CONTROLLER``: the largest initial tilt the controller brings back to balanced."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import InputError

ORDER = 32

__all__ = ["ORDER", "register"]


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
            "Both signs are searched (the IMU's gyro bias breaks the symmetry): positive_deg and "
            "negative_deg are the largest start of each sign that balances, the capture angle "
            "the smaller magnitude of the two."
        ),
    )
    parser.add_argument(
        "controller", metavar="CONTROLLER", help="a name from controllers/ or a controller file"
    )
    from ._common import add_loop_options

    add_loop_options(parser, "supply", "anti_windup", "current_limit_a", "sensor")
    parser.add_argument(
        "--json",
        action="store_true",
        help="print JSON {controller, supply_v, model, crown_radius_m, capture_angle_deg, "
        "positive_deg, negative_deg, ...} instead of text (crown_radius_m: null on the hinge; "
        "negative_deg <= 0)",
    )
    add_loop_options(parser, "model")
    parser.add_argument(
        "--params",
        metavar="FILE",
        help="a parameter file (TOML, [bike] table; e.g. from 'sbtwb identify'; default Table I)",
    )
    parser.add_argument(
        "--crown-radius-m",
        type=float,
        default=None,
        metavar="M",
        help="the wheels model's tyre crown radius [m] (default 0.02); needs --model wheels",
    )
    parser.set_defaults(run=_run, controller_key="CONTROLLER")  # how its errors name it


def _wheels(args: argparse.Namespace, model: str) -> Any:
    """The wheels model's parameters (``WheelParameters``), None on the hinge."""
    if model == "hinge":
        if args.crown_radius_m is not None:
            raise InputError(
                "needs --model wheels", key="--crown-radius-m", value=args.crown_radius_m
            )
        return None
    from ..wheel_parameters import WheelParameters

    if args.crown_radius_m is None:
        return WheelParameters()
    try:
        return WheelParameters(crown_radius_m=args.crown_radius_m)
    except InputError as exc:
        raise InputError(exc.message, key="--crown-radius-m", value=args.crown_radius_m) from None


def _model_simulate(wheels: Any, model: str = "wheels") -> Any:
    """The loop's simulate on the ``model`` kind with ``wheels`` (None: the default hinge)."""
    if wheels is None:
        return None
    from dataclasses import replace

    from ..loop import simulate

    def run(config: Any, controller: Any, **kwargs: Any) -> Any:
        on_wheels = replace(config, loop=replace(config.loop, model=model), wheels=wheels)
        return simulate(on_wheels, controller, **kwargs)

    return run


def _record(res: Any, model: str, crown_radius_m: float | None) -> dict[str, Any]:
    """The JSON record of a capture search (``crown_radius_m`` None on the hinge)."""
    return {
        "controller": res.controller,
        "supply_v": res.supply_v,
        "current_limit_a": res.current_limit_a,
        "anti_windup": res.anti_windup,
        "sensor": res.sensor,
        "model": model,
        "crown_radius_m": crown_radius_m,
        "capture_angle_deg": res.capture_angle_deg,
        "positive_deg": res.positive_deg,
        "negative_deg": res.negative_deg,
        "first_failure_deg": res.first_failure_deg,
        "resolution_deg": res.resolution_deg,
        "bracket_deg": list(res.bracket_deg),
        "duration_s": res.duration_s,
        "top_captured": res.top_captured,
        "monotonic": res.monotonic,
        "violations": res.violations,
        "trials": [list(t) for t in res.trials],
    }


def _run(args: argparse.Namespace) -> int:
    from ._common import loop_settings

    loop = loop_settings(args)
    wheels = _wheels(args, loop.model)  # bad --model options fail before the heavy imports

    from ..capture import capture_angle
    from ..plant import BikeParameters, load_parameters
    from ._common import dumps, load_named_controller

    supply, limit, anti_windup = loop.supply_v, loop.current_limit_a, loop.anti_windup
    spec = load_named_controller(args)

    model_simulate = _model_simulate(wheels, loop.model)
    crown = None if wheels is None else float(wheels.crown_radius_m)

    def progress(theta0: float, outcome: str) -> None:
        print(f"  theta0 = {_deg(theta0):>8} deg: {outcome}", file=sys.stderr, flush=True)

    supply_text = "unlimited" if supply is None else f"{supply:g} V"
    if limit is not None:
        supply_text += f", current limit {limit:g} A"
    supply_text += f", anti-windup {anti_windup}, {loop.sensor.model} sensor, model {loop.model}"
    if crown is not None:
        supply_text += f" (crown radius {crown:g} m)"
    print(f"capture angle of {spec.name}, supply {supply_text}:", file=sys.stderr, flush=True)
    res = capture_angle(
        spec.system,
        name=spec.name,
        supply_v=supply,
        params=load_parameters(args.params) if args.params else BikeParameters(),
        anti_windup=anti_windup,
        sensor=loop.sensor.model,
        current_limit_a=limit,
        progress=progress,
        simulate=model_simulate,
    )
    if args.json:
        print(dumps(_record(res, loop.model, crown)))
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
            f"start tried that balanced on the weaker side; {_deg(res.first_failure_deg)} deg, "
            f"the smallest there that did not (supply {supply_text}; {len(res.trials)} runs of "
            f"{res.duration_s:g} s)"
        )
    print(
        f"  by sign: {_deg(res.positive_deg)} deg positive, {_deg(res.negative_deg)} deg negative"
        " (the largest start of each sign that balanced)"
    )
    if res.violations:
        print("not monotonic: " + "; ".join(res.violations))
    return 0
