"""``sbtwb export CONTROLLER --rate HZ``: the controller as C99 code for a microcontroller."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError

ORDER = 45

__all__ = ["ORDER", "register"]

_FLAGS = {
    "form": "--form",
    "anti_windup": "--anti-windup",
    "precision": "--precision",
    "supply_v": "--supply-v",
    "rate_hz": "--rate",
}
"""The library's parameter names (the keys of its errors) and the options that set them."""


def _in_flags(exc: InputError) -> InputError:
    """A library error restated in the command's terms: its key and its advice name options."""
    if exc.file is not None or exc.key not in _FLAGS:
        return exc
    message = exc.message
    for name, flag in _FLAGS.items():
        message = message.replace(f"(use {name} ", f"(use {flag} ")
    return InputError(message, key=_FLAGS[exc.key], value=exc.value, has_value=exc.has_value)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` subcommand."""
    from ._common import add_loop_options

    parser = subparsers.add_parser(
        "export",
        help="write the controller as C99 code (IDENT.h, IDENT.c) for a microcontroller",
        description=(
            "Discretise a controller at the loop rate (as the simulation does) and write "
            "DIR/IDENT.h and DIR/IDENT.c (IDENT: the controller's name with every non-identifier "
            "character replaced by _): C99, no dynamic memory, only <math.h>. IDENT_step(s, "
            "measurements) returns the voltage to apply, clamped to +-IDENT_SUPPLY_V, with the "
            "anti-windup inside; IDENT_step_bounded takes the bounds of the sample; a sample with "
            "a NaN or infinite measurement is refused (state untouched, the last output held, "
            "s->rejected counted). An export whose rounded coefficients lose a pole is refused. "
            "--form sos is a biquad cascade in CMSIS-DSP arm_biquad_cascade_df2T_f32 coefficient "
            "order (one input only); --form ss the simulation's own state-space matrices. "
            "Exit code 0, 2 for bad input."
        ),
    )
    parser.add_argument(
        "controller",
        metavar="CONTROLLER",
        help="a controller name from controllers/ or a path to a controller file",
    )
    add_loop_options(parser, "rate")
    parser.add_argument(
        "--precision",
        choices=("float32", "float64"),
        default="float32",
        help="REAL is float or double (default float32)",
    )
    parser.add_argument(
        "--form",
        choices=("sos", "ss"),
        default="ss",
        help="biquad cascade (sos) or state space (ss, default)",
    )
    add_loop_options(
        parser,
        "discretization",
        "anti_windup",
        "supply_v",
        anti_windup={
            "metavar": None,
            "help": "what the state does while the output is clamped, as the loop's [simulation] "
            "anti_windup (default conditioning; --form sos: none or conditioning)",
        },
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument(
        "--json", action="store_true", help="print a JSON record of what was written"
    )
    parser.set_defaults(run=_run, controller_key="CONTROLLER")  # how its errors name it


def _run(args: argparse.Namespace) -> int:
    from ..export import c_source, realize
    from ..fileio import staged_folder, write_atomic
    from ..formatting import dumps
    from ._common import load_named_controller, loop_values

    loop = loop_values(args)
    rate, supply_v = loop["loop_rate_hz"], loop["supply_v"]
    spec = load_named_controller(args)
    try:
        r = realize(spec.system, rate, args.form, loop["discretization"], loop["anti_windup"])
        src = c_source(r, spec.name, precision=args.precision, supply_v=supply_v)
    except InputError as exc:
        raise _in_flags(exc) from None
    out = Path(args.out)
    header, source = out / f"{src.ident}.h", out / f"{src.ident}.c"
    with staged_folder(out) as stage:  # both files appear together, 0644 under umask 022
        write_atomic(stage / header.name, src.header)
        write_atomic(stage / source.name, src.source)
    record: dict[str, Any] = {
        "controller": spec.name,
        "ident": src.ident,
        "header": str(header),
        "source": str(source),
        "form": r.form,
        "precision": args.precision,
        "rate_hz": rate,
        "discretization": loop["discretization"],
        "anti_windup": r.anti_windup,
        "supply_v": supply_v,
        "n_inputs": r.n_inputs,
        "n_states": r.order,
    }
    if r.sos is not None:
        record["n_sections"] = int(r.sos.shape[0])
    if args.json:
        print(dumps(record))
    else:
        print(f"wrote {header} and {source}", file=sys.stderr)
    return 0
