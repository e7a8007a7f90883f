"""Names the subcommands share, re-exported from the neutral modules that define them.

JSON output lives in :mod:`sbtwb_sim.formatting`, file output in :mod:`sbtwb_sim.fileio`; the
library uses those modules directly (imports run one way: commands use the library).
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import InputError
from ..fileio import prepare_out_dir, staged_folder, write_atomic
from ..formatting import dumps, to_jsonable

__all__ = [
    "add_loop_options",
    "dumps",
    "parse_current_limit",
    "prepare_out_dir",
    "staged_folder",
    "to_jsonable",
    "write_atomic",
]


def add_loop_options(parser: Any) -> None:
    """``--anti-windup`` and ``--current-limit-a`` (issue 9; keys in scenarios/README.md)."""
    from ..sim.config import ANTI_WINDUP

    parser.add_argument(
        "--anti-windup",
        choices=ANTI_WINDUP,
        metavar="SCHEME",
        help=f"anti-windup of the loop: {', '.join(ANTI_WINDUP)} (default: the scenario's "
        "[simulation] anti_windup, itself 'conditioning' by default)",
    )
    parser.add_argument(
        "--current-limit-a",
        metavar="A",
        help="the motor driver's current limit in amperes (default: the bicycle's "
        "[bike] current_limit_a, none by default)",
    )


def parse_current_limit(text: str | None) -> float | None:
    """``--current-limit-a``: a positive finite number of amperes (None when not given)."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise InputError(
            "must be a number of amperes", key="--current-limit-a", value=text
        ) from None
    if not (math.isfinite(value) and value > 0):
        raise InputError("must be finite and positive", key="--current-limit-a", value=text)
    return value
