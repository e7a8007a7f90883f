"""How numbers and records are shown: text formatting and JSON, shared by the library and CLI.

Neutral module: the commands (``sbtwb analyze``, ``reduce``, ``run``, ...) and the paper's
report both use it; it imports nothing of the project.

Conventions: ``inf`` / ``-inf`` for infinities (never ``-``), ``-`` only for a missing value
(None), integers as integers, complex numbers as ``a+bj``. JSON has no NaN or infinity: they
become ``null``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["dumps", "fmt", "fmt_complex", "fmt_count", "fmt_percent", "to_jsonable"]


def fmt(x: Any, digits: int = 4, *, fixed: bool = False) -> str:
    """A number with ``digits`` significant digits (``fixed``: ``digits`` decimals).

    ``-`` for None, ``inf``/``-inf`` for infinities, ``nan`` for NaN, ``yes``/``no`` for booleans,
    integers (Python or numpy) exactly.
    """
    if x is None:
        return "-"
    if isinstance(x, bool | np.bool_):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, complex | np.complexfloating):
        return fmt_complex(x, digits)
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}f}" if fixed else f"{x:.{digits}g}"


def fmt_percent(x: Any, digits: int = 3) -> str:
    """A fraction as a percentage with ``digits`` significant digits (``0.0123`` -> ``1.23 %``).

    ``-`` for None; infinities and NaN as in :func:`fmt` (``inf %``).
    """
    if x is None:
        return "-"
    return f"{fmt(float(x) * 100, digits)} %"


def fmt_complex(z: Any, digits: int = 4) -> str:
    """``a+bj`` with ``digits`` significant digits, real numbers without the imaginary part."""
    if z is None:
        return "-"
    z = complex(z)
    if z.imag == 0.0:
        return fmt(z.real, digits)
    return f"{z.real:.{digits}g}{z.imag:+.{digits}g}j"


def fmt_count(x: Any) -> str:
    """A count computed in floating point (e.g. a winding number): the nearest integer.

    A value more than 1e-3 away from an integer is shown with 4 digits and ``(not an
    integer)``, so that a bad count is not hidden by the rounding.
    """
    if x is None:
        return "-"
    x = float(x)
    if not math.isfinite(x):
        return fmt(x)
    nearest = round(x)
    if abs(x - nearest) <= 1e-3:
        return str(int(nearest))
    return f"{x:.4g} (not an integer)"


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays and complex numbers into JSON-friendly values.

    Non-finite floats become ``None`` (JSON has no NaN or infinity); complex numbers become
    ``[re, im]``; paths become strings.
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
