"""``sbtwb paper --out DIR``: the paper's results regenerated, with what is reproduced."""

from __future__ import annotations

import argparse
import sys

ORDER = 10

__all__ = ["ORDER", "register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``paper`` subcommand."""
    parser = subparsers.add_parser(
        "paper",
        help="regenerate the paper's results: report.md, results.json, PNG figures",
        description=(
            "Analyse every controller of the paper twice, as printed (controllers/paper_*.toml) "
            "and as this project computes it from eq. (7) with every reduction method at orders "
            "3, 4, 5: closed-loop verdict (hidden modes reported), gain/phase/delay margins, the "
            "response to an initial tilt of pi/180. Writes DIR/report.md (Table II side by side, "
            "each claim of the paper marked reproduced or not, with the numbers), "
            "DIR/results.json and the figures (Fig. 5, 6, 8, 9 and Bode plots) as PNG, built in a "
            "temporary folder beside DIR and moved into it at the end (Ctrl-C leaves DIR as it "
            "was). Prints one progress line per step on stderr. Exit code 0, 2 for bad input "
            "(e.g. DIR not writable), 130 when interrupted."
        ),
    )
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="output folder (created if missing)"
    )
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from ..errors import command_options
    from ..paper import run_paper

    with command_options({"out": "--out"}):
        run_paper(args.out, progress=lambda line: print(line, file=sys.stderr, flush=True))
    return 0
