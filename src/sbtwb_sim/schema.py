"""One small declarative schema for the project's TOML documents.

Scenario, campaign, controller, parameter and design files are checked with the same pieces:

- :class:`Key`: one key's type and admissible range, checked and normalised by :meth:`Key.check`;
- :func:`check_keys`: a table's keys against the allowed ones (the unknown one is the error);
- :func:`read_table`: a table's present keys through their :class:`Key`, the required ones
  enforced;
- :class:`Reader`: typed access to one table, remembering which keys were read, so that
  :meth:`Reader.done` rejects the rest;
- :func:`err` and :func:`in_file`: the one way an error is made, and how it gains its file's name.

Every error is an :class:`~sbtwb_sim.errors.InputError` naming the file, the dotted key and the
value, on one line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .errors import InputError

__all__ = [
    "Key",
    "Reader",
    "check_fields",
    "check_keys",
    "err",
    "in_file",
    "is_number",
    "read_table",
    "string",
]


def err(file: str | None, key: str | None, value: Any, message: str) -> InputError:
    """The error ``FILE: KEY = VALUE: message`` (the value shown even when it is None)."""
    return InputError(message, file=file, key=key, value=value, has_value=True)


def in_file(
    exc: InputError, file: str | None, *, key: str | None = None, suffix: str = ""
) -> InputError:
    """``exc`` as raised for ``file`` (its key replaced by ``key`` when given, its message
    followed by ``suffix``)."""
    return InputError(
        exc.message + suffix,
        file=file,
        key=exc.key if key is None else key,
        value=exc.value,
        has_value=exc.has_value,
    )


def is_number(value: Any) -> bool:
    """An int or a float, not a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class Key:
    """One key of a document: its type and its admissible range.

    Attributes
    ----------
    name : str
        The key as written in the file.
    kind : {"float", "int", "choice", "supply", "optional_float"}
        ``supply``: a positive number, ``"unlimited"`` or ``inf``; ``optional_float``: a number or
        absent (None).
    lo, hi : float or None
        Bounds; ``lo_open``/``hi_open`` make them strict.
    choices : tuple of str
        The allowed strings of a ``choice`` key.
    required : bool
        The key must be present (no default).
    """

    name: str
    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | list[str] = ()
    required: bool = False

    def range_text(self) -> str:
        """The admissible range in words, e.g. ``"> 0 and <= 600"``."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self._text(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self._text(self.hi)}")
        text = " and ".join(parts)
        if self.kind == "supply":
            return f"{text}, or 'unlimited' / inf"
        return text

    def _text(self, x: float) -> str:
        return str(int(x)) if self.kind == "int" else f"{x:g}"

    def in_range(self, value: float) -> bool:
        """Whether a number lies inside the bounds."""
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return False
        return not (self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi))

    def check(self, value: Any, key: str) -> Any:
        """Type- and range-check one value; return it normalised (float, int, str or None).

        ``key`` is the dotted name the error shows. A ``supply`` key maps ``inf`` to None (the
        string ``"unlimited"`` is the file's spelling, mapped by the parser); an
        ``optional_float`` accepts None.
        """
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise err(None, key, value, f"must be {self.range_text()}")
            return value
        if value is None and self.kind in ("supply", "optional_float"):
            return None
        if not is_number(value):
            kind = "an integer" if self.kind == "int" else "a number"
            raise err(None, key, value, f"must be {kind} ({self.range_text()})")
        if self.kind == "int":
            if not isinstance(value, int):
                raise err(None, key, value, f"must be an integer ({self.range_text()})")
            if not self.in_range(value):
                raise err(None, key, value, f"out of range: must be {self.range_text()}")
            return int(value)
        number = float(value)
        if self.kind == "supply" and number == math.inf:
            return None
        if not math.isfinite(number):
            raise err(None, key, value, "must be finite")
        if not self.in_range(number):
            raise err(None, key, value, f"out of range: must be {self.range_text()}")
        return number


def check_fields(obj: Any, keys: Sequence[Key], where: str) -> None:
    """Check and normalise the fields of a frozen dataclass named by ``keys`` (in their order)."""
    for spec in keys:
        value = getattr(obj, spec.name)
        checked = spec.check(value, f"{where}.{spec.name}")
        if checked is not value:
            object.__setattr__(obj, spec.name, checked)


def check_keys(
    table: Any, allowed: Sequence[str], file: str | None, where: str, unknown: str | None = None
) -> dict[str, Any]:
    """``table`` itself when it is a table whose every key is in ``allowed``.

    The unknown key's error is ``unknown`` when given, else it lists the known keys:
    ``unknown key (known in [TABLE]: a, b)``.
    """
    if not isinstance(table, dict):
        raise err(file, where, table, "must be a table")
    for key, value in table.items():
        if key not in allowed:
            message = unknown or (
                f"unknown key (known in [{where.split('.')[0]}]: {', '.join(allowed)})"
            )
            raise err(file, f"{where}.{key}" if where else key, value, message)
    return table


def read_table(table: Any, specs: Sequence[Key], file: str | None, where: str) -> dict[str, Any]:
    """The keys of ``table`` that are present, unchecked (their types and ranges are the typed
    object's own checks), after the unknown and the missing required keys are rejected."""
    table = check_keys(table, [k.name for k in specs], file, where)
    out: dict[str, Any] = {}
    for spec in specs:
        if spec.name in table:
            out[spec.name] = table[spec.name]
        elif spec.required:
            raise InputError("missing (required)", file=file, key=f"{where}.{spec.name}")
    return out


def string(value: Any, file: str | None, key: str) -> str:
    """``value`` when it is a string."""
    if not isinstance(value, str):
        raise err(file, key, value, "must be a string")
    return value


class Reader:
    """Typed access to one table with errors naming the file and the dotted key.

    Every key read is remembered; :meth:`done` rejects the others as unknown.
    """

    def __init__(self, table: Any, file: str | None, where: str, unknown: str = "") -> None:
        if not isinstance(table, dict):
            raise InputError("must be a table", file=file, key=where or None, value=table)
        self.table = table
        self.file = file
        self.where = where
        self.unknown = unknown
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        """The dotted key of ``name`` in this table."""
        return f"{self.where}.{name}" if self.where else name

    def error(self, name: str, message: str, value: Any = None) -> InputError:
        """An error at key ``name`` (its value shown unless None)."""
        return InputError(message, file=self.file, key=self.key(name), value=value)

    def has(self, name: str) -> bool:
        """Whether the table has ``name``."""
        return name in self.table

    def raw(self, name: str, default: Any = None) -> Any:
        """The value of ``name`` as written (``default`` when absent)."""
        self.used.add(name)
        return self.table.get(name, default)

    def number(self, name: str, default: Any = None, *, positive: bool = True) -> Any:
        """A finite float (positive unless told), or None when absent without a default."""
        value = self.raw(name, default)
        if value is None:
            return None
        if not is_number(value):
            raise self.error(name, "must be a number", value)
        if not math.isfinite(value) or (positive and value <= 0):
            raise self.error(
                name, "must be finite and positive" if positive else "must be finite", value
            )
        return float(value)

    def integer(self, name: str, default: int, lo: int = 1) -> int:
        """An integer at least ``lo``."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise self.error(name, f"must be an integer >= {lo}", value)
        return int(value)

    def string(self, name: str, default: str | None = None, choices: Sequence[str] = ()) -> Any:
        """A string (one of ``choices`` when given), or None when absent without a default."""
        value = self.raw(name, default)
        if value is None:
            return None
        if not isinstance(value, str):
            raise self.error(name, "must be a string", value)
        if choices and value not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}", value)
        return value

    def numbers(self, name: str, default: tuple[float, ...]) -> tuple[float, ...]:
        """A positive number or a non-empty list of them, as a tuple of floats."""
        value = self.raw(name, list(default))
        if is_number(value):
            value = [value]
        ok = isinstance(value, list) and value and all(is_number(v) for v in value)
        if not ok or not all(math.isfinite(v) and v > 0 for v in value):
            raise self.error(name, "must be a positive number or a non-empty list of them", value)
        return tuple(float(v) for v in value)

    def sub(self, name: str) -> Reader:
        """The reader of the sub-table ``name`` (an empty one when absent)."""
        self.used.add(name)
        return Reader(self.table.get(name, {}), self.file, self.key(name), self.unknown)

    def done(self) -> None:
        """Reject every key that was not read."""
        for name, value in self.table.items():
            if name not in self.used:
                raise self.error(name, f"unknown key{self.unknown}", value)
