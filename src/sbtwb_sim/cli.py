"""The ``sbtwb`` command line.

Each subcommand lives in its own module of :mod:`sbtwb_sim.commands`, which exposes
``register(subparsers)`` (adding its parser with ``set_defaults(run=...)``) and an integer
``ORDER`` that places it in ``--help``. Heavy imports happen inside the command, not at start-up.

Exit codes: 0 success, 1 a run that completed but failed its purpose (documented per command),
2 bad input (one line on stderr naming the file, the key and the value), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from . import __version__, commands
from .errors import InputError


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line with exit code 2 (argparse's convention)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``sbtwb`` parser with every subcommand of :mod:`sbtwb_sim.commands` registered."""
    parser = _Parser(
        prog="sbtwb",
        description="Design, reduce and test balance controllers of a reaction-wheel bicycle.",
    )
    parser.add_argument("--version", action="version", version=f"sbtwb-sim {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_Parser)
    modules = [
        importlib.import_module(f"{commands.__name__}.{info.name}")
        for info in pkgutil.iter_modules(commands.__path__)
        if not info.name.startswith("_")
    ]
    for module in sorted(modules, key=lambda m: (getattr(m, "ORDER", 100), m.__name__)):
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sbtwb`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    run = getattr(args, "run", None)
    if run is None:
        parser.print_help()
        return 2
    try:
        return int(run(args) or 0)
    except InputError as exc:
        print(f"sbtwb: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sbtwb: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
