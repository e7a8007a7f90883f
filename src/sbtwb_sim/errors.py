"""User-facing errors.

Every problem with what a user gave us (a file, a name, an order, a value) is raised as an
:class:`InputError`. The command-line interface prints it as one line and exits with code 2; library
callers can catch it like any ``ValueError``.
"""

from __future__ import annotations

from typing import Any


class InputError(ValueError):
    """Bad user input: a malformed file, an unknown name, an impossible value.

    Parameters
    ----------
    message : str
        What is wrong, in one sentence.
    file : str, optional
        The file the value came from.
    key : str, optional
        The key (or option) that holds the bad value.
    value : Any, optional
        The offending value, shown with ``repr``.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        key: str | None = None,
        value: Any = None,
        has_value: bool | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.key = key
        self.value = value
        self.has_value = (value is not None) if has_value is None else has_value
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """The error as a single line: ``FILE: KEY = VALUE: message``."""
        parts: list[str] = []
        if self.file is not None:
            parts.append(str(self.file))
        if self.key is not None:
            where = str(self.key)
            if self.has_value:
                where += f" = {self.value!r}"
            parts.append(where)
        elif self.has_value:
            parts.append(f"value {self.value!r}")
        parts.append(self.message)
        return ": ".join(parts).replace("\n", " ")


class ReductionError(InputError):
    """A model-order reduction that cannot be done as asked (an impossible order, a bad system)."""
