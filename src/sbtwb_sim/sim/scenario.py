"""Scenario files: parse and validate ``scenarios/*.toml`` into :class:`SimConfig` objects.

The format is documented in ``scenarios/README.md``; this module is its single implementation.
A file has these tables (all but ``[scenario]`` optional)::

    [scenario]      name, description, controllers = [...], params = "bike.toml"
    [simulation]    the scalar keys of SimConfig (duration_s, theta0_deg, supply_v, ...)
    [sensor]        the keys of SensorConfig
    [bike]          keys of BikeParameters (e.g. current_limit_a), over the params file
    [wheels]        the keys of WheelParameters (only with simulation.model = "wheels")
    [[push]]        one table per push (time_s, force_n, duration_s, height_m)
    [[wind]]        one table per wind interval (start_s, stop_s, force_n, height_m)
    [[load]]        one table per payload (mass_kg, height_m, add_s, remove_s, offset_m)
    [sweep]         key = "push.0.force_n", values = [...]: one run per value

Every problem is an :class:`~sbtwb_sim.errors.InputError` naming the file, the key (a dotted path
such as ``push.0.force_n``) and the value. This module only maps keys: it rejects unknown tables
and keys and reports missing required ones; types, ranges and the checks between keys are the
config's own (:class:`~sbtwb_sim.sim.config.SimConfig` validates itself), and the error gains the
file's name here. ``supply_v = "unlimited"`` (or ``inf``) is the paper's
ideal actuator (``SimConfig.supply_v = None``).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import read_toml
from ..paths import resolve_named_file, scenarios_dir
from ..plant import BikeParameters, load_parameters
from .config import KEYS, Key, LoadChange, Push, SensorConfig, SimConfig, Wind
from .wheel_parameters import WheelParameters

__all__ = [
    "KEYS",
    "UNLIMITED",
    "Key",
    "Scenario",
    "Variant",
    "available",
    "load_scenario",
    "parse_scenario",
    "resolve_scenario_path",
]

#: How an unlimited supply (the paper's ideal actuator) is written in a scenario file.
UNLIMITED = "unlimited"


_SCENARIO_KEYS = ("name", "description", "controllers", "params")
_SWEEP_KEYS = ("key", "values")
_ARRAYS = ("push", "wind", "load")  # arrays of tables: [[push]], [[wind]], [[load]]
_TOP = ("scenario", "simulation", "sensor", "bike", "wheels", *_ARRAYS, "sweep")
_MAX_SWEEP = 10_000


@dataclass(frozen=True)
class Variant:
    """One configuration of a scenario: the base one, or one value of its sweep.

    Attributes
    ----------
    config : SimConfig
        The experiment.
    sweep_key : str or None
        The swept dotted key (``"push.0.force_n"``), None without a sweep.
    sweep_value : Any
        The value of this variant (as written in the file).
    """

    config: SimConfig
    sweep_key: str | None = None
    sweep_value: Any = None

    @property
    def label(self) -> str:
        """``""`` without a sweep, else ``"push.0.force_n=20"``."""
        if self.sweep_key is None:
            return ""
        return f"{self.sweep_key}={self.sweep_value}"


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file.

    Attributes
    ----------
    name, description : str
        From the ``[scenario]`` table (the name defaults to the file's stem).
    path : Path or None
        The file it was read from.
    text : str
        The file's content, verbatim (recordings store it).
    controllers : tuple of str
        Default controllers: names from ``controllers/`` or paths (already made relative to the
        working directory, or absolute).
    params : BikeParameters or None
        The bicycle: ``params = "file.toml"`` with the file's own ``[bike]`` keys over it (None: the
        paper's Table I).
    params_path : Path or None
        That file.
    config : SimConfig
        The configuration without the sweep (the file's own values).
    variants : tuple of Variant
        One per sweep value, or just ``Variant(config)``.
    """

    name: str
    description: str
    path: Path | None
    text: str
    controllers: tuple[str, ...]
    params: BikeParameters | None
    params_path: Path | None
    config: SimConfig
    variants: tuple[Variant, ...]
    sweep_key: str | None = None
    sweep_values: tuple[Any, ...] = ()
    base_dir: Path | None = None
    _raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def with_seed(self, seed: int) -> Scenario:
        """The same scenario with ``simulation.seed`` replaced (a seed sweep still wins)."""
        raw = copy.deepcopy(self._raw)
        raw.setdefault("simulation", {})["seed"] = seed
        try:
            return parse_scenario(
                raw,
                file=str(self.path) if self.path else None,
                text=self.text,
                base_dir=self.base_dir,
                default_name=self.name,
            )
        except InputError as exc:
            raise InputError(exc.message, key="--seed", value=seed) from None


def available() -> list[str]:
    """Names of the scenario files shipped in ``scenarios/``."""
    return sorted(p.stem for p in scenarios_dir().glob("*.toml"))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """``scenarios/NAME.toml`` for a bare name, else the path itself (which must exist)."""
    return resolve_named_file(name_or_path, scenarios_dir(), "scenario")


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario file (by name from ``scenarios/`` or by path).

    Raises
    ------
    InputError
        A missing file, invalid TOML, an unknown key, a wrong type or an out-of-range value; the
        message names the file, the dotted key and the value.
    """
    path = resolve_scenario_path(name_or_path)
    file = str(path)
    text, raw = read_toml(path, "a scenario file")
    return parse_scenario(raw, file=file, text=text, base_dir=path.parent, default_name=path.stem)


def _err(file: str | None, key: str, value: Any, message: str) -> InputError:
    return InputError(message, file=file, key=key, value=value, has_value=True)


def _check_keys(table: Any, allowed: Sequence[str], file: str | None, where: str) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise _err(file, where, table, "must be a table")
    for key, value in table.items():
        if key not in allowed:
            raise _err(
                file,
                f"{where}.{key}",
                value,
                f"unknown key (known in [{where.split('.')[0]}]: {', '.join(allowed)})",
            )
    return table


def _value(spec: Key, value: Any) -> Any:
    """Map one value of the file onto the config's field: ``"unlimited"`` is the unlimited supply.

    Types and ranges are checked by the config classes themselves (:mod:`sbtwb_sim.sim.config`).
    """
    if spec.kind == "supply" and value == UNLIMITED:
        return None
    return value


def _table(table: Any, specs: Sequence[Key], file: str | None, where: str) -> dict[str, Any]:
    """Check a table against its key specs; returns only the keys present, converted."""
    table = _check_keys(table, [k.name for k in specs], file, where)
    out: dict[str, Any] = {}
    for spec in specs:
        key = f"{where}.{spec.name}"
        if spec.name not in table:
            if spec.required:
                raise InputError("missing (required)", file=file, key=key)
            continue
        out[spec.name] = _value(spec, table[spec.name])
    return out


def _string(value: Any, file: str | None, key: str) -> str:
    if not isinstance(value, str):
        raise _err(file, key, value, "must be a string")
    return value


def _config(raw: dict[str, Any], file: str | None) -> SimConfig:
    """The SimConfig of a raw document (the sweep already applied)."""
    simulation = _table(raw.get("simulation", {}), KEYS["simulation"], file, "simulation")
    sensor_table = _table(raw.get("sensor", {}), KEYS["sensor"], file, "sensor")
    wheels_table = _table(raw.get("wheels", {}), KEYS["wheels"], file, "wheels")
    lists: dict[str, list[Any]] = {}
    kinds: dict[str, Callable[..., Any]] = {"push": Push, "wind": Wind, "load": LoadChange}
    for name in _ARRAYS:
        items = raw.get(name, [])
        if not isinstance(items, list):
            raise _err(file, name, items, f"must be an array of tables, written [[{name}]]")
        lists[name] = [
            kinds[name](**_table(item, KEYS[name], file, f"{name}.{i}"))
            for i, item in enumerate(items)
        ]
    try:  # the config validates itself; the error gains the file's name
        return SimConfig(
            **simulation,
            sensor=SensorConfig(**sensor_table),
            wheels=WheelParameters(**wheels_table),
            pushes=tuple(lists["push"]),
            winds=tuple(lists["wind"]),
            loads=tuple(lists["load"]),
        )
    except InputError as exc:
        raise InputError(
            exc.message, file=file, key=exc.key, value=exc.value, has_value=exc.has_value
        ) from None


def _set_path(raw: dict[str, Any], dotted: str, value: Any, file: str | None) -> None:
    """Set ``raw[table][index][key] = value`` for a sweep key; errors name ``sweep.key``."""
    parts = dotted.split(".")
    table = parts[0]
    if table in ("simulation", "sensor", "wheels") and len(parts) == 2:
        if parts[1] not in [k.name for k in KEYS[table]]:
            raise _err(file, "sweep.key", dotted, f"[{table}] has no key {parts[1]!r}")
        raw.setdefault(table, {})
        if not isinstance(raw[table], dict):
            raise _err(file, table, raw[table], "must be a table")
        raw[table][parts[1]] = value
        return
    if table in _ARRAYS and len(parts) == 3:
        if parts[2] not in [k.name for k in KEYS[table]]:
            raise _err(file, "sweep.key", dotted, f"[[{table}]] has no key {parts[2]!r}")
        items = raw.get(table, [])
        if not parts[1].isdigit() or not isinstance(items, list) or int(parts[1]) >= len(items):
            count = len(items) if isinstance(items, list) else 0
            raise _err(
                file,
                "sweep.key",
                dotted,
                f"the file has {count} [[{table}]] table(s), indexed from 0",
            )
        if not isinstance(items[int(parts[1])], dict):
            raise _err(file, f"{table}.{parts[1]}", items[int(parts[1])], "must be a table")
        items[int(parts[1])][parts[2]] = value
        return
    raise _err(
        file,
        "sweep.key",
        dotted,
        "must be simulation.KEY, sensor.KEY, wheels.KEY, push.N.KEY, wind.N.KEY or load.N.KEY",
    )


def parse_scenario(
    raw: dict[str, Any],
    *,
    file: str | None = None,
    text: str = "",
    base_dir: Path | None = None,
    default_name: str = "scenario",
) -> Scenario:
    """Validate a scenario document (the parsed TOML) into a :class:`Scenario`.

    Parameters
    ----------
    raw : dict
        The TOML document.
    file : str, optional
        Its file name, for error messages.
    text : str
        The file's text, kept verbatim in the result.
    base_dir : Path, optional
        Folder against which ``params`` and controller paths are resolved (the scenario's folder).
    default_name : str
        Name when ``[scenario]`` has none.
    """
    if not isinstance(raw, dict):
        raise InputError("must be a TOML document", file=file)
    for key, value in raw.items():
        if key not in _TOP:
            raise _err(file, key, value, f"unknown table or key (known: {', '.join(_TOP)})")
    if "scenario" not in raw:
        raise InputError(
            "missing the [scenario] table (name, description, controllers)",
            file=file,
            key="scenario",
        )
    head = _check_keys(raw["scenario"], _SCENARIO_KEYS, file, "scenario")
    name = _string(head.get("name", default_name), file, "scenario.name")
    if not name.strip():
        raise _err(file, "scenario.name", name, "must not be empty")
    description = _string(head.get("description", ""), file, "scenario.description")
    base = base_dir if base_dir is not None else Path(".")

    if "controllers" not in head:
        raise InputError(
            "missing (a list of controller names or paths)", file=file, key="scenario.controllers"
        )
    names = head["controllers"]
    if not isinstance(names, list) or not names:
        raise _err(
            file, "scenario.controllers", names, "must be a non-empty list of names or paths"
        )
    resolved: list[str] = []
    for i, entry in enumerate(names):
        entry = _string(entry, file, f"scenario.controllers.{i}")
        p = Path(entry)
        if p.suffix == ".toml" or len(p.parts) > 1:
            p = p if p.is_absolute() else base / p
            if not p.is_file():
                what = (
                    "is a folder, not a controller file"
                    if p.is_dir()
                    else "no such controller file"
                )
                raise _err(file, f"scenario.controllers.{i}", entry, f"{what} ({p})")
            resolved.append(str(p))
        else:
            resolved.append(entry)

    params = params_path = None
    if "params" in head:
        entry = _string(head["params"], file, "scenario.params")
        params_path = Path(entry) if Path(entry).is_absolute() else base / entry
        if not params_path.is_file():
            what = (
                "is a folder, not a parameter file"
                if params_path.is_dir()
                else "no such parameter file"
            )
            raise _err(file, "scenario.params", entry, f"{what} ({params_path})")
        params = load_parameters(params_path)
    if "bike" in raw:  # [bike] keys override the parameter file (or Table I)
        bike = _check_keys(raw["bike"], [f.name for f in fields(BikeParameters)], file, "bike")
        try:
            params = replace(params or BikeParameters(), **bike)
        except InputError as exc:
            raise InputError(
                exc.message, file=file, key=f"bike.{exc.key}", value=exc.value, has_value=True
            ) from None

    config = _config(raw, file)
    sweep_key: str | None = None
    sweep_values: tuple[Any, ...] = ()
    variants: tuple[Variant, ...] = (Variant(config),)
    if "sweep" in raw:
        sweep = _check_keys(raw["sweep"], _SWEEP_KEYS, file, "sweep")
        for key in _SWEEP_KEYS:
            if key not in sweep:
                raise InputError("missing (required)", file=file, key=f"sweep.{key}")
        sweep_key = _string(sweep["key"], file, "sweep.key")
        values = sweep["values"]
        if not isinstance(values, list) or not values or len(values) > _MAX_SWEEP:
            raise _err(file, "sweep.values", values, f"must be a list of 1 to {_MAX_SWEEP} values")
        built = []
        for value in values:
            variant_raw = copy.deepcopy(raw)
            _set_path(variant_raw, sweep_key, value, file)
            try:
                built.append(Variant(_config(variant_raw, file), sweep_key, value))
            except InputError as exc:
                raise InputError(
                    f"{exc.message} (a value of [sweep] values)",
                    file=file,
                    key=exc.key,
                    value=exc.value,
                    has_value=exc.has_value,
                ) from None
        sweep_values = tuple(values)
        variants = tuple(built)

    return Scenario(
        name=name,
        description=description,
        path=Path(file) if file else None,
        text=text,
        controllers=tuple(resolved),
        params=params,
        params_path=params_path,
        config=config,
        variants=variants,
        sweep_key=sweep_key,
        sweep_values=sweep_values,
        base_dir=base_dir,
        _raw=copy.deepcopy(raw),
    )
