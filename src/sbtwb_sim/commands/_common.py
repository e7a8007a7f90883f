"""Helpers shared by the subcommands: JSON output and atomic file writes."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays and complex numbers into JSON-friendly values.

    Non-finite floats become ``None`` (JSON has no NaN or infinity); complex numbers become
    ``[re, im]``.
    """
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, complex):
        return [to_jsonable(value.real), to_jsonable(value.imag)]
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    return value


def dumps(value: Any) -> str:
    """JSON text of ``value`` (see :func:`to_jsonable`), indented."""
    return json.dumps(to_jsonable(value), indent=2)


def prepare_out_dir(path: str | Path, option: str = "--out") -> Path:
    """Create an output folder, or raise InputError if it cannot be written."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=out, prefix=".probe", delete=True)
        probe.close()
    except OSError as exc:
        raise InputError(
            f"cannot write there ({exc.strerror})", key=option, value=str(path)
        ) from None
    return out


def write_atomic(path: str | Path, text: str) -> Path:
    """Write text to ``path`` via a temporary file and a rename: never a half-written file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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
