"""``sbtwb learn SPEC.toml --out PATH``: a linear balance policy by Augmented Random Search."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..settings import SUPPLY_V

ORDER = 37

__all__ = ["ORDER", "register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``learn`` subcommand."""
    parser = subparsers.add_parser(
        "learn",
        help="learn a linear controller by Augmented Random Search on the Gymnasium env",
        description=(
            "Learn a linear balance policy on sbtwb/Balance-v0's vector environment by "
            "Augmented Random Search (Mania, Guy and Recht 2018), from zero gains, seeded by "
            "the spec (format: docs/envs.md), and write it as a controller file (a static gain "
            "on tilt, tilt_rate and wheel_speed) that run, capture, campaign and export take. "
            f"Also writes the learning curve (PNG) and prints the capture angle at {SUPPLY_V:g} V "
            "(ideal sensor, as 'sbtwb capture'). Progress on stderr."
        ),
    )
    parser.add_argument("spec", metavar="SPEC", help="a learn spec (TOML)")
    parser.add_argument("--out", required=True, metavar="PATH", help="controller file to write")
    parser.add_argument(
        "--curve",
        metavar="PNG",
        help="the learning curve's file (default: beside PATH, STEM_learning.png)",
    )
    parser.add_argument(
        "--seed", type=int, metavar="N", help="the search's seed (overrides the spec's)"
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ..errors import InputError
    from ..fileio import check_file_target

    out = Path(args.out)
    if out.suffix != ".toml":
        raise InputError("must be a .toml file", key="--out", value=args.out)
    curve = Path(args.curve) if args.curve else out.with_name(f"{out.stem}_learning.png")
    check_file_target(out)
    check_file_target(curve, "--curve")
    from .. import controllers
    from ..capture import capture_angle
    from ..envs.options import BalanceOptions
    from ..learn import learn, learning_curve, load_spec, write_controller
    from ._common import dumps

    spec = load_spec(args.spec)
    if args.seed is not None:
        if args.seed < 0:
            raise InputError("must be >= 0", key="--seed", value=args.seed)
        spec = replace(spec, seed=args.seed)
    supply = BalanceOptions.read(**spec.env).supply_v  # checks the [env] options first

    def report(it: int, ret: float, wall: float) -> None:
        if it % 10 == 0:
            print(f"  iteration {it}: return {ret:.1f}, {wall:.0f} s", file=sys.stderr, flush=True)

    print(f"learning {spec.name} from {args.spec} (seed {spec.seed}) ...", file=sys.stderr)
    result = learn(spec, report)
    write_controller(spec, result, supply, out)
    cap = capture_angle(controllers.load(str(out)), name=spec.name)
    write_controller(spec, result, supply, out, f"; capture angle {cap.capture_angle_deg:.3f} deg "
                     f"at {SUPPLY_V:g} V (ideal sensor)")  # fmt: skip
    learning_curve(spec, result, curve)
    figures = {
        "controller": str(out),
        "curve": str(curve),
        "seed": spec.seed,
        "iterations": len(result.returns),
        "wall_s": result.wall_s[-1] if result.wall_s else 0.0,
        "final_return": result.returns[-1] if result.returns else 0.0,
        "capture_angle_deg": cap.capture_angle_deg,
        "gain": result.gain.tolist(),
    }
    if args.json:
        print(dumps(figures))
    else:
        print(
            f"{spec.name}: {figures['iterations']} iterations in {figures['wall_s']:.0f} s, "
            f"capture angle {cap.capture_angle_deg:.3f} deg at {SUPPLY_V:g} V; wrote {out} "
            f"and {curve}"
        )
    return 0
