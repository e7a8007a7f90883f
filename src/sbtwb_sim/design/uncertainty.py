"""Uncertainty sets: boxes of parameter intervals (``[uncertainty]``, ``[intervals]``).

A set is an interval ``[lo, hi]`` per uncertain :class:`~sbtwb_sim.plant.BikeParameters` field
(absolute values, SI units), a payload's mass and height intervals and the top of the
largest-payload search (:mod:`.robust` computes the margin over it). Read from a design spec's
``[uncertainty]`` table (:func:`parse_uncertainty`) or from an identified parameter file's
``[intervals]`` (:func:`read_intervals_file`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import read_toml
from ..plant import PARAMETER_KEYS
from ..schema import is_number

__all__ = [
    "LINEAR_KEYS",
    "MAX_INTERVALS",
    "UncertaintySet",
    "parse_uncertainty",
    "read_intervals_file",
]

MAX_INTERVALS = 10
"""At most this many non-degenerate parameter intervals (2^10 corners, times the payload's)."""

_PAYLOAD_KEYS = ("payload_kg", "payload_height_m")

LINEAR_KEYS = ("I1", "h1", "I2", "h2", "m1", "m2", "Ke", "Km", "R", "a", "g")
"""The parameters of eq. (5), the linear plant the robust margin is computed on."""


@dataclass(frozen=True)
class UncertaintySet:
    """A box of parameter intervals (module docstring).

    Attributes
    ----------
    intervals : dict of str to (float, float)
        ``BikeParameters`` field -> ``(lo, hi)`` [SI units]; the others stay nominal.
    payload_kg, payload_height_m : (float, float)
        The payload's mass [kg] and height above the contact line [m] intervals.
    payload_search_max_kg : float
        The top of the largest-payload search [kg].
    """

    intervals: dict[str, tuple[float, float]] = field(default_factory=dict)
    payload_kg: tuple[float, float] = (0.0, 0.0)
    payload_height_m: tuple[float, float] = (0.3, 0.3)
    payload_search_max_kg: float = 50.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: every interval as ``[lo, hi]``."""
        out: dict[str, Any] = {k: list(v) for k, v in self.intervals.items()}
        out["payload_kg"] = list(self.payload_kg)
        out["payload_height_m"] = list(self.payload_height_m)
        out["payload_search_max_kg"] = self.payload_search_max_kg
        return out


def _interval(value: Any, file: str | None, key: str) -> tuple[float, float]:
    """``[lo, hi]`` or a number (a fixed value), finite, ``0 <= lo <= hi``."""
    pair = [value, value] if is_number(value) else value
    ok = isinstance(pair, list) and len(pair) == 2 and all(is_number(v) for v in pair)
    ok = ok and all(math.isfinite(v) for v in pair) and 0.0 <= pair[0] <= pair[1]
    if not ok:
        raise InputError(
            "must be [lo, hi] (0 <= lo <= hi, finite) or a number", file=file, key=key, value=value
        )
    return float(pair[0]), float(pair[1])


def parse_uncertainty(
    table: Mapping[str, Any], *, file: str | None, where: str = "uncertainty"
) -> UncertaintySet:
    """An ``[uncertainty]`` table: ``NAME = [lo, hi]`` per parameter, the payload's intervals.

    Raises
    ------
    InputError
        An unknown key, a malformed or empty interval, a parameter interval reaching zero, more
        than :data:`MAX_INTERVALS` non-degenerate parameter intervals.
    """
    if not isinstance(table, Mapping):
        raise InputError("must be a table", file=file, key=where, value=table)
    intervals: dict[str, tuple[float, float]] = {}
    payload: dict[str, tuple[float, float]] = {}
    top = 50.0
    for name, value in table.items():
        key = f"{where}.{name}"
        if name in PARAMETER_KEYS:
            lo, hi = _interval(value, file, key)
            if lo <= 0.0:
                raise InputError("a parameter must stay positive", file=file, key=key, value=value)
            intervals[name] = (lo, hi)
        elif name in _PAYLOAD_KEYS:
            payload[name] = _interval(value, file, key)
        elif name == "payload_search_max_kg":
            if not is_number(value) or not (math.isfinite(value) and value > 0):
                raise InputError("must be finite and positive", file=file, key=key, value=value)
            top = float(value)
        else:
            known = ", ".join((*PARAMETER_KEYS, *_PAYLOAD_KEYS, "payload_search_max_kg"))
            raise InputError(f"unknown key (known: {known})", file=file, key=key, value=value)
    _check_count(intervals, file, where)
    d = UncertaintySet()
    return UncertaintySet(
        intervals,
        payload.get("payload_kg", d.payload_kg),
        payload.get("payload_height_m", d.payload_height_m),
        top,
    )


def _check_count(
    intervals: Mapping[str, tuple[float, float]], file: str | None, where: str
) -> None:
    wide = [k for k, (lo, hi) in intervals.items() if hi > lo]
    if len(wide) > MAX_INTERVALS:
        message = f"at most {MAX_INTERVALS} parameter intervals (2^n corners)"
        raise InputError(message, file=file, key=where, value=wide)


def read_intervals_file(path: str | Path, base: UncertaintySet) -> UncertaintySet:
    """The ``[intervals]`` of an identified parameter file over ``base``'s payload and search.

    The file is the project's parameter format plus ``[intervals] NAME = [lo, hi]`` (what ``sbtwb
    identify`` writes); the intervals of eq. (5)'s parameters (:data:`LINEAR_KEYS`) are taken,
    those of the other bicycle parameters (friction) are not part of the linear plant and are
    left out; a name that is no bicycle parameter is an error.
    """
    file = str(path)
    _, doc = read_toml(Path(path), "a parameter file with intervals")
    table = doc.get("intervals")
    if not isinstance(table, dict) or not table:
        raise InputError(
            "missing (a table NAME = [lo, hi])", file=file, key="intervals", value=table
        )
    for name, value in table.items():
        if name not in PARAMETER_KEYS:
            raise InputError(
                f"unknown parameter (known: {', '.join(PARAMETER_KEYS)})",
                file=file,
                key=f"intervals.{name}",
                value=value,
            )
    plant = {k: v for k, v in table.items() if k in LINEAR_KEYS}
    parsed = parse_uncertainty(plant, file=file, where="intervals")
    return replace(base, intervals=parsed.intervals)
