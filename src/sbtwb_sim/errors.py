"""User-facing errors.

Every problem with what a user gave us (a file, a name, an order, a value) is raised as an
:class:`InputError`. The command-line interface prints it as one line and exits with code 2; library
callers can catch it like any ``ValueError``.

The library names a bad argument by its parameter's name (``key="out"``, and in a message as
```resume```), never by a command-line option; a command puts the error in its own terms with
:func:`command_options` (``out`` -> ``--out``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from typing import Any

__all__ = ["InputError", "ReductionError", "command_options"]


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
        """The error as a single line: ``FILE: KEY = VALUE: message``.

        A table value (a dict, such as a whole section of a document) is shown as ``{...}``,
        not spelt out.
        """
        parts: list[str] = []
        shown = "{...}" if isinstance(self.value, dict) else repr(self.value)
        if self.file is not None:
            parts.append(str(self.file))
        if self.key is not None:
            where = str(self.key)
            if self.has_value:
                where += f" = {shown}"
            parts.append(where)
        elif self.has_value:
            parts.append(f"value {shown}")
        parts.append(self.message)
        return ": ".join(parts).replace("\n", " ")

    def in_command_terms(self, options: Mapping[str, str]) -> InputError:
        """This error with the library's parameter names replaced by a command's options.

        Parameters
        ----------
        options : mapping parameter name -> option
            E.g. ``{"out": "--out"}``. The key is replaced when it is a parameter name (an error
            about a file's key, which has ``file``, is left alone); in the message each
            ```name``` is.

        Returns
        -------
        InputError
            This error, changed in place (so that its traceback is kept).
        """
        if self.file is None and self.key in options:
            self.key = options[self.key]
        for name, option in options.items():
            self.message = self.message.replace(f"`{name}`", option)
        self.args = (self.one_line(),)
        return self


class ReductionError(InputError):
    """A model-order reduction that cannot be done as asked (an impossible order, a bad system)."""


@contextlib.contextmanager
def command_options(options: Mapping[str, str]) -> Iterator[None]:
    """Raise an :class:`InputError` of the block in a command's terms (``in_command_terms``)."""
    try:
        yield
    except InputError as exc:
        exc.in_command_terms(options)
        raise
