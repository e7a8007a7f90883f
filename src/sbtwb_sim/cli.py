"""The ``sbtwb`` command line.

Each subcommand lives in its own module of :mod:`sbtwb_sim.commands`, which exposes
``register(subparsers)`` (adding its parser with ``set_defaults(run=...)``) and an integer
``ORDER`` that places it in ``--help``. Heavy imports happen inside the command, not at start-up,
and the cheap checks of the arguments (the loop options' values, the named scenario, controller
and campaign files) run before the command, so that a bad value is reported at once.

Exit codes: 0 success, 1 a run that completed but failed its purpose (documented per command),
2 bad input (one line on stderr naming the file, the key and the value), 130 interrupted (Ctrl-C,
or SIGTERM, which is handled as Ctrl-C so that partial output is finished or removed, never left
half-written; a Ctrl-C inside a simulation, ``SimulationInterrupted``, too), 141 when stdout is
closed early (``sbtwb ... | head``: a quiet exit, no message).
No command ends in a traceback on bad input: a file or folder that cannot be read or written is one
line with exit code 2, and so is a request too large for memory.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys
import threading
import warnings
from collections.abc import Sequence

from . import __version__, commands
from .errors import InputError, command_options
from .testpoints import reached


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


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM: raise KeyboardInterrupt, so that the Ctrl-C paths finish or remove the output."""
    raise KeyboardInterrupt


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    """A warning as one line, ``sbtwb: warning: ...``, without the source line that raised it."""
    return (
        f"sbtwb: warning: {str(message).splitlines()[0] if str(message) else category.__name__}\n"
    )


def _quiet_broken_pipe() -> int:
    """stdout was closed by its reader: point it at /dev/null (no error at exit) and stop."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover - stdout without a file descriptor
        pass
    return 141


def _os_error_line(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    what = exc.strerror or str(exc)
    if isinstance(exc, IsADirectoryError):
        what = "is a folder, not a file"
    return f"{where}{what}"


def _simulation_interrupted(exc: BaseException) -> bool:
    """The loop's ``SimulationInterrupted`` (a Ctrl-C inside a simulation), without importing
    the loop (it is only raised once the loop has been imported)."""
    kernel = sys.modules.get("sbtwb_sim.loop.kernel")
    return kernel is not None and isinstance(exc, kernel.SimulationInterrupted)


def _names_exist(args: argparse.Namespace) -> None:
    """The cheap checks of the arguments, before a command imports the heavy libraries: the
    loop options' values, the named scenario, controller(s) and campaign files and that a
    ``--params`` file exists.

    The same checks the commands make later (the same messages); a bad value is reported in
    well under a second instead of after the numerical libraries have loaded.
    """
    from .commands._common import loop_changes
    from .paths import campaigns_dir, controllers_dir, resolve_named_file, scenarios_dir

    loop_changes(args)
    folders = {
        "scenario": scenarios_dir(),
        "controller": controllers_dir(),
        "campaign": campaigns_dir(),
    }
    for kind, folder in folders.items():
        given = getattr(args, kind, None)
        if isinstance(given, str):  # a positional argument: named as its command names it
            with command_options({kind: getattr(args, f"{kind}_key", kind)}):
                resolve_named_file(given, folder, kind)
            continue
        with command_options({kind: f"--{kind}"}):  # a repeatable option (--controller)
            for name in given or []:
                resolve_named_file(name, folder, kind)
    params = getattr(args, "params", None)
    if isinstance(params, str) and not os.path.exists(params):  # --params FILE of any command
        from .errors import InputError

        raise InputError("no such file", key="--params", value=params)


def _dispatch(argv: Sequence[str] | None) -> int:
    """Parse the command line and run the command (the exceptions are translated by main)."""
    reached("startup")
    parser = build_parser()
    args = parser.parse_args(argv)
    run = getattr(args, "run", None)
    if run is None:
        parser.print_help()
        return 2
    _names_exist(args)
    return int(run(args) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sbtwb`` console script; returns the exit code."""
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    formatwarning = warnings.formatwarning
    warnings.formatwarning = _one_line_warning
    try:
        code = _dispatch(argv)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except InputError as exc:
        print(f"sbtwb: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sbtwb: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(
            "sbtwb: error: not enough memory for this request (a shorter duration or fewer runs "
            "needs less)",
            file=sys.stderr,
        )
        return 2
    except OSError as exc:  # a file the command reads or writes; the library names the rest
        print(f"sbtwb: error: {_os_error_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:
        if not _simulation_interrupted(exc):
            raise
        print("sbtwb: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.formatwarning = formatwarning
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
