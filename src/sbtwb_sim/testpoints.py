"""Named points of a command's work where a test can have the process signal itself.

``SBTWB_SIGNAL_AT=POINT:SIGNAL`` (``POINT`` one of :data:`POINTS`, ``SIGNAL`` ``INT`` or
``TERM``) makes the process send itself that signal the first time it reaches the point, as a
Ctrl-C or a ``kill`` at that moment would: the interrupt tests use it so that their timing does
not depend on the machine's speed. Unset (always, outside those tests), :func:`reached` does
nothing but read one environment variable.

This module is neutral: it imports nothing of the project.
"""

from __future__ import annotations

import os
import signal

__all__ = ["ENV", "POINTS", "reached"]

ENV = "SBTWB_SIGNAL_AT"
"""The environment variable read by :func:`reached`."""

POINTS = ("startup", "midway", "simulating", "writing")
"""``startup``: before the command line is parsed; ``midway``: a controller file read (or a
result computed, not yet printed); ``simulating``: a simulation under way (1 % of its samples
done); ``writing``: an output file (or staged folder) written but not yet moved into place."""

_PID = os.getpid()  # a worker forked from this process has another id: it never signals


def reached(point: str) -> None:
    """Send this process the signal ``SBTWB_SIGNAL_AT`` names if it names ``point``.

    Parameters
    ----------
    point : str
        One of :data:`POINTS`.
    """
    spec = os.environ.get(ENV)
    if not spec:
        return
    where, _, name = spec.partition(":")
    if where != point or os.getpid() != _PID:
        return
    os.environ.pop(ENV, None)  # once: the signal's own handling may pass the point again
    os.kill(os.getpid(), getattr(signal, f"SIG{name or 'INT'}"))
