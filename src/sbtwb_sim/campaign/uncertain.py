"""``[uncertain] from_params``: a campaign's uncertain bicycle parameters from an identified
parameter file's 95 % intervals.

The file is what ``sbtwb identify`` writes (``docs/identify.md``): the project's parameter format
plus ``[intervals] NAME = [lo, hi]``. Its intervals are read by
:func:`~sbtwb_sim.design.uncertainty.read_intervals_file`, the reader of ``sbtwb design
--uncertainty``, so a campaign and a design see the same box: the intervals of eq. (5)'s
parameters; the others (friction, whose interval may reach below zero) are not sampled. Each
non-degenerate interval becomes ``bike.NAME`` uniform over ``[lo, hi]`` (``docs/campaigns.md``
says why uniform).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..design.uncertainty import UncertaintySet, read_intervals_file
from ..errors import InputError
from ..schema import check_keys, err

__all__ = ["UNCERTAIN_KEYS", "interval_bounds"]

UNCERTAIN_KEYS = ("from_params",)
"""The keys of a campaign's ``[uncertain]`` table."""


def _path(entry: Any, file: str | None, base: Path) -> Path:
    key = "uncertain.from_params"
    if not isinstance(entry, str) or not entry:
        raise err(file, key, entry, "must be the path of a parameter file with [intervals]")
    path = Path(entry)
    path = path if path.is_absolute() else base / path
    if not path.is_file():
        what = "is a folder" if path.is_dir() else "no such file"
        raise err(file, key, entry, f"{what} (a path relative to the campaign file)")
    return path


def interval_bounds(
    table: Any, file: str | None, base: Path
) -> tuple[Path, dict[str, tuple[float, float]]]:
    """The file an ``[uncertain]`` table names and its intervals ``bike.NAME -> (lo, hi)``.

    Parameters
    ----------
    table : Any
        The campaign's ``[uncertain]`` table, ``from_params = "PATH"``.
    file : str or None
        The campaign file (for the messages).
    base : Path
        The folder a relative ``PATH`` is taken from (the campaign file's).

    Returns
    -------
    (Path, dict)
        The parameter file and, per ``bike.NAME`` key whose interval is wider than a point, its
        ``(lo, hi)`` in the parameter's SI unit, in the file's order.

    Raises
    ------
    InputError
        An unknown key, a missing file, a file without ``[intervals]``, an unknown parameter name
        in it or a malformed interval; the message names the file, the key and the value.
    """
    check_keys(table, UNCERTAIN_KEYS, file, "uncertain")
    if "from_params" not in table:
        raise InputError(
            "missing (the path of a parameter file with [intervals])",
            file=file,
            key="uncertain.from_params",
        )
    path = _path(table["from_params"], file, base)
    box = read_intervals_file(path, UncertaintySet())
    bounds = {f"bike.{k}": (lo, hi) for k, (lo, hi) in box.intervals.items() if hi > lo}
    return path, bounds
