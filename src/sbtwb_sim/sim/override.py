"""A scenario with another parameter file (``sbtwb run --params FILE``).

The file replaces the scenario's ``[scenario] params``; the scenario's own ``[bike]`` keys still
override it, as they override the file they name.
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

from ..plant import read_bike, read_parameter_file
from .scenario import Scenario

__all__ = ["with_params_file"]


def with_params_file(scenario: Scenario, path: str | Path) -> Scenario:
    """``scenario`` on the bicycle of the parameter file ``path`` (module docstring).

    Raises
    ------
    InputError
        The file is missing or malformed (naming it, the key and the value).
    """
    params, limit = read_parameter_file(path)
    raw = tomllib.loads(scenario.text) if scenario.text else {}
    if "bike" in raw:
        file = str(scenario.path) if scenario.path else None
        params, own = read_bike(raw["bike"], file=file, where="bike", base=params)
        limit = own if own is not None else limit
    out = replace(scenario, params=params, params_path=Path(path))
    if limit is None:
        return out
    return out.with_configs(lambda c: replace(c, loop=replace(c.loop, current_limit_a=limit)))
