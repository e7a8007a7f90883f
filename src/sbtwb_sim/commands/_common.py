"""Names the subcommands share, re-exported from the neutral modules that define them.

JSON output lives in :mod:`sbtwb_sim.formatting`, file output in :mod:`sbtwb_sim.fileio`; the
library uses those modules directly (imports run one way: commands use the library).
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any

from ..errors import InputError, command_options
from ..fileio import prepare_out_dir, staged_folder, write_atomic
from ..formatting import dumps, to_jsonable
from ..settings import (
    ANTI_WINDUP,
    DEFAULT_ANTI_WINDUP,
    DISCRETIZATIONS,
    LOOP_KEYS,
    MODEL_KIND_NAMES,
    SENSOR_MODELS,
    SUPPLY_V,
    LoopSettings,
    SensorConfig,
    check_loop_rate,
    check_supply,
)

__all__ = [
    "add_loop_options",
    "dumps",
    "load_named_controller",
    "loop_settings",
    "loop_values",
    "parse_current_limit",
    "parse_supply",
    "prepare_out_dir",
    "staged_folder",
    "to_jsonable",
    "write_atomic",
]

#: The loop options a command may take: the option's argparse arguments (its default is None:
#: not given, so that the loop's own default, or the scenario's value, applies).
_LOOP_OPTIONS: dict[str, tuple[str, dict[str, Any]]] = {
    "rate": (
        "--rate",
        {
            "type": float,
            "required": True,
            "metavar": "HZ",
            "help": f"loop rate [Hz], {LOOP_KEYS[0].range_text()} (a scenario's loop_rate_hz)",
        },
    ),
    "discretization": (
        "--discretization",
        {
            "choices": DISCRETIZATIONS,
            "help": "how the controller is discretised (the loop's key; default tustin)",
        },
    ),
    "supply": (
        "--supply",
        {
            "metavar": "V",
            "help": f"supply limit in volts, or 'unlimited' (default {SUPPLY_V:g}, the paper's "
            "motor)",
        },
    ),
    "supply_v": (
        "--supply-v",
        {
            "type": float,
            "metavar": "V",
            "help": f"the supply voltage IDENT_step clamps to [V] (default {SUPPLY_V:g})",
        },
    ),
    "anti_windup": (
        "--anti-windup",
        {
            "choices": ANTI_WINDUP,
            "metavar": "SCHEME",
            "help": f"anti-windup of the loop: {', '.join(ANTI_WINDUP)} (default "
            f"'{DEFAULT_ANTI_WINDUP}')",
        },
    ),
    "current_limit_a": (
        "--current-limit-a",
        {
            "metavar": "A",
            "help": "the motor driver's current limit in amperes (default: none)",
        },
    ),
    "sensor": (
        "--sensor",
        {
            "choices": SENSOR_MODELS,
            "help": "the sensors of every trial: ideal (the true tilt, default) or imu (the IMU "
            "and encoder models with the defaults of the shipped scenarios, seed 0)",
        },
    ),
    "model": (
        "--model",
        {
            "choices": MODEL_KIND_NAMES,
            "help": "the MuJoCo model kind ([simulation] model): hinge (default), wheels (the "
            "bicycle on two wheels on a floor) or steer (on two wheels, the front one steerable)",
        },
    ),
}


#: The help of the options whose default a scenario file sets, for a command that reads one.
_SCENARIO_HELP: dict[str, str] = {
    "anti_windup": f"anti-windup of the loop: {', '.join(ANTI_WINDUP)} (default: the scenario's "
    f"[simulation] anti_windup, itself '{DEFAULT_ANTI_WINDUP}' by default)",
    "current_limit_a": "the motor driver's current limit in amperes (default: the bicycle's "
    "[bike] current_limit_a, none by default)",
}


def add_loop_options(
    parser: Any, *names: str, scenario: bool = False, **overrides: dict[str, Any]
) -> None:
    """Add the named loop options (``"anti_windup"``, ``"current_limit_a"``, ``"supply"``,
    ``"supply_v"``, ``"sensor"``, ``"model"``, ``"rate"``, ``"discretization"``) to a command.

    Without names: ``--anti-windup`` and ``--current-limit-a``. ``scenario``: the command reads
    a scenario file, whose values are the defaults the help names. ``overrides`` replace
    argparse arguments of one option (``model={"help": ...}``); keys are in
    ``scenarios/README.md``.
    """
    for name in names or ("anti_windup", "current_limit_a"):
        flag, kwargs = _LOOP_OPTIONS[name]
        if scenario and name in _SCENARIO_HELP:
            kwargs = {**kwargs, "help": _SCENARIO_HELP[name]}
        parser.add_argument(flag, **{**kwargs, **overrides.get(name, {})})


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


def parse_supply(text: str) -> float | None:
    """``--supply``: a positive number of volts, or ``unlimited``/``inf`` (None)."""
    if text.strip().lower() in ("unlimited", "inf", "+inf"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise InputError(
            "must be a number of volts or 'unlimited'", key="--supply", value=text
        ) from None
    try:
        return check_supply(value, "--supply")
    except InputError:
        raise InputError("must be positive (or 'unlimited')", key="--supply", value=text) from None


def _supply_v(value: float) -> float:
    """``--supply-v``: a finite positive voltage (the exported code clamps to it)."""
    try:
        return check_supply(value, "--supply-v", unlimited=False)  # type: ignore[return-value]
    except InputError:
        raise InputError(
            "must be a finite positive voltage", key="--supply-v", value=value
        ) from None


def loop_changes(args: Any) -> dict[str, Any]:
    """The :class:`~sbtwb_sim.settings.LoopSettings` fields the command line gives (the options
    not given are left out), each checked with an error naming its option."""
    given = {k: getattr(args, k, None) for k in _LOOP_OPTIONS}
    parse = {
        "rate": ("loop_rate_hz", _rate),
        "discretization": ("discretization", str),
        "supply": ("supply_v", parse_supply),
        "supply_v": ("supply_v", _supply_v),
        "anti_windup": ("anti_windup", str),
        "current_limit_a": ("current_limit_a", parse_current_limit),
        "sensor": ("sensor", lambda model: SensorConfig(model=model)),
        "model": ("model", str),
    }
    return {
        parse[name][0]: parse[name][1](value) for name, value in given.items() if value is not None
    }


def _rate(value: float) -> float:
    """``--rate``: a loop rate in the range a scenario's ``loop_rate_hz`` takes."""
    return check_loop_rate(value, "--rate")


def loop_values(args: Any) -> dict[str, Any]:
    """Every :class:`~sbtwb_sim.settings.LoopSettings` field: the command line's value, else the
    loop's default (for a command that does not simulate, such as ``export``)."""
    defaults = {f.name: getattr(_DEFAULT_LOOP, f.name) for f in fields(LoopSettings)}
    return {**defaults, **loop_changes(args)}


_DEFAULT_LOOP = LoopSettings()


def loop_settings(args: Any, base: LoopSettings | None = None) -> LoopSettings:
    """``base`` (default: the loop's defaults) with the command line's loop options applied."""
    changes = loop_changes(args)
    loop = _DEFAULT_LOOP if base is None else base
    return replace(loop, **changes) if changes else loop


def load_named_controller(args: Any) -> Any:
    """``controllers.load_spec(args.controller)``; an error about the name (not about a file's
    key) names the controller as the command's parser does (``args.controller_key``, e.g.
    ``CONTROLLER``)."""
    from .. import controllers

    with command_options({"controller": getattr(args, "controller_key", "controller")}):
        return controllers.load_spec(args.controller)
