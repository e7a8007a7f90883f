"""``sbtwb identify LOG --out params.toml``: the bicycle and its sensors from a logged run."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from ..errors import InputError

if TYPE_CHECKING:
    from ..ident.fit import Identification

ORDER = 38

__all__ = ["ORDER", "register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``identify`` subcommand."""
    parser = subparsers.add_parser(
        "identify",
        help="identify the bicycle and its sensors from a logged run (mujoco.sysid)",
        description=(
            "Fit the bicycle's parameters (gravity term, inertia about the contact line, flywheel "
            "inertia, motor constant, winding resistance when the current is logged, viscous and "
            "Coulomb bearing friction) and the sensors' (gyro and accelerometer bias, delay) to a "
            "log (docs/identify.md: CSV or Parquet, written by 'sbtwb run --log-csv' or on the "
            "bike) by multiple shooting on mujoco.sysid. Writes the project's parameter file "
            "with 95 % intervals; reports the combinations the log determines, the correlation "
            "matrix and a whiteness test of the residuals. Exit code 0, 2 for bad input (a bad "
            "log names the file, the column and the row)."
        ),
    )
    parser.add_argument("log", metavar="LOG", help="the log (.csv, or .parquet)")
    parser.add_argument("--out", required=True, metavar="FILE", help="the parameter file to write")
    parser.add_argument(
        "--prior",
        metavar="PARAMS",
        help="a parameter file: the starting point, and the masses, h2, gear, gravity (and R "
        "without a current column) the fit keeps (default: the paper's Table I)",
    )
    parser.add_argument(
        "--report", metavar="DIR", help="also write signals.png, parameters.md, identify.rrd"
    )
    parser.add_argument(
        "--delay-s",
        type=float,
        metavar="S",
        help="hold the sensor delay at S seconds instead of fitting it",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from ..fileio import check_file_target
    from ..formatting import dumps
    from ..ident.fit import identify
    from ..ident.logfile import read_log
    from ..ident.output import result_json, write_params
    from ..plant import BikeParameters, load_parameters

    check_file_target(args.out, "--out")
    if args.delay_s is not None and not 0.0 <= args.delay_s <= 0.01:
        raise InputError("must be in [0, 0.01] s", key="--delay-s", value=args.delay_s)
    prior = load_parameters(args.prior) if args.prior else BikeParameters()
    log = read_log(args.log)
    result = identify(log, prior, delay_s=args.delay_s, quiet=False)
    write_params(result, prior, str(args.log), args.out)
    print(f"parameters written to {args.out}", file=sys.stderr)
    if args.report:
        from ..ident.report import write_report

        write_report(result, args.report)
        print(f"report written to {args.report}", file=sys.stderr)
    if args.json:
        print(dumps(result_json(result, prior, str(args.log))))
    else:
        print(_summary(result))
    return 0


def _summary(r: Identification) -> str:
    from ..ident.fit import COMBINATIONS

    lines = [f"identified from {r.windows} windows of {r.window_s:g} s in {r.seconds:.1f} s"]
    for k, v in r.combos.items():
        lines.append(f"  {k:22s} {v:12.6g} +- {r.combo_intervals[k]:.3g}   {COMBINATIONS[k]}")
    for n in r.free:
        lines.append(f"  {n:22s} {r.values[n]:12.6g} +- {r.intervals[n]:.3g}")
    verdict = "fits (residuals white)" if r.fits else "DOES NOT FIT: residuals not white"
    tests = ", ".join(f"{k} p = {w['p']:.3g}" for k, w in r.whiteness.items())
    lines.append(f"  model {verdict}: {tests}")
    return "\n".join(lines)
