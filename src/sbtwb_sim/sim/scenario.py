"""Scenario files: parse and validate ``scenarios/*.toml`` into :class:`SimConfig` objects.

The format is documented in ``scenarios/README.md``; this module is its single implementation.
A file has these tables (all but ``[scenario]`` optional)::

    [scenario]      name, description, controllers = [...], params = "bike.toml"
    [simulation]    the task's scalar keys of SimConfig (duration_s, theta0_deg, ...) and the
                    loop's of LoopSettings (loop_rate_hz, supply_v, anti_windup, ...)
    [sensor]        the keys of SensorConfig
    [bike]          keys of BikeParameters over the params file, and the driver's
                    current_limit_a (LoopSettings.current_limit_a)
    [wheels]        the keys of WheelParameters (only with simulation.model = "wheels"/"steer")
    [ride]          the keys of RideSettings (only with simulation.model = "steer"): speed
                    profile (speed_change_s, final_speed_m_s, speed_ramp_s), turn
                    (turn_radius_m or steer_deg, turn_start_s, turn_ramp_s), steering law
                    (steering, steer_frequency_hz, ...), servo (servo_kp_n_m_rad, ...)
    [[push]]        one table per push (time_s, force_n, duration_s, height_m)
    [[wind]]        one table per wind interval (start_s, stop_s, force_n, height_m)
    [[load]]        one table per payload (mass_kg, height_m, add_s, remove_s, offset_m)
    [[faults]]      one table per fault (kind, start_s, duration_s, supply_v, rate_rad_s, counts)
    [battery]       the battery as the supply (ocv_v, empty_v, internal_resistance_ohm,
                    capacity_ah, soc); ``simulation.supply_v`` then defaults to its ocv_v
    [sweep]         key = "push.0.force_n", values = [...]: one run per value
    [excitation]    prbs_v, prbs_hold_s, lean_deg, lean_period_s, lean_ramp_s, start_s, seed: the
                    identification experiment's signals (:mod:`sbtwb_sim.sim.excitation`)

Every problem is an :class:`~sbtwb_sim.errors.InputError` naming the file, the key (a dotted path
such as ``push.0.force_n``) and the value. This module only maps keys: it rejects unknown tables
and keys and reports missing required ones; types, ranges and the checks between keys are the
config's own (:class:`~sbtwb_sim.sim.config.SimConfig` and
:class:`~sbtwb_sim.settings.LoopSettings` validate themselves), and the error gains the file's
name here. ``supply_v = "unlimited"`` (or ``inf``) is the paper's ideal actuator
(``LoopSettings.supply_v = None``).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import read_toml
from ..paths import resolve_named_file, scenarios_dir
from ..plant import BikeParameters, read_bike, read_parameter_file
from ..riding.settings import RideSettings
from ..schema import Key, check_keys, err, in_file, read_table, string
from ..settings import LOOP_KEYS, BatteryConfig, LoopSettings, SensorConfig
from ..wheel_parameters import WheelParameters
from .config import KEYS, Fault, LoadChange, Push, SimConfig, Wind
from .excitation import Excitation, read_excitation

__all__ = [
    "KEYS",
    "UNLIMITED",
    "Key",
    "Scenario",
    "Variant",
    "available",
    "build_config",
    "config_tables",
    "load_scenario",
    "parse_scenario",
    "resolve_scenario_path",
]

#: How an unlimited supply (the paper's ideal actuator) is written in a scenario file.
UNLIMITED = "unlimited"


_SCENARIO_KEYS = ("name", "description", "controllers", "params")
_SWEEP_KEYS = ("key", "values")
_ARRAYS = ("push", "wind", "load", "faults")  # arrays of tables: [[push]], ..., [[faults]]
_TABLES = ("simulation", "sensor", "wheels", "ride", "battery")  # tables of keys
_TOP = (
    "scenario",
    "simulation",
    "sensor",
    "bike",
    "wheels",
    "ride",
    "battery",
    *_ARRAYS,
    "sweep",
    "excitation",
)
_MAX_SWEEP = 10_000
_EVENTS: dict[str, Callable[..., Any]] = {
    "push": Push,
    "wind": Wind,
    "load": LoadChange,
    "faults": Fault,
}
_LOOP_NAMES = {k.name for k in LOOP_KEYS}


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
    excitation : Excitation or None
        The ``[excitation]`` table (:mod:`sbtwb_sim.sim.excitation`), None without one.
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
    excitation: Excitation | None = None

    def with_configs(self, change: Callable[[SimConfig], SimConfig]) -> Scenario:
        """The same scenario with ``change`` applied to its configuration and every variant's."""
        variants = tuple(replace(v, config=change(v.config)) for v in self.variants)
        return replace(self, config=change(self.config), variants=variants)

    def with_seed(self, seed: int) -> Scenario:
        """The same scenario with ``simulation.seed`` replaced (a seed sweep still wins)."""

        def reseed(config: SimConfig) -> SimConfig:
            return replace(config, seed=seed)

        try:
            reseeded = self.with_configs(reseed)
        except InputError as exc:
            raise InputError(exc.message, key="--seed", value=seed) from None
        if self.sweep_key != "simulation.seed":
            return reseeded
        return replace(reseeded, variants=self.variants)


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


def _file_value(spec: Key, value: Any) -> Any:
    """One value as the file writes it, for the config's field: ``"unlimited"`` is the unlimited
    supply. Types and ranges are the config classes' own checks."""
    if spec.kind == "supply" and value == UNLIMITED:
        return None
    return value


def config_tables(config: SimConfig) -> dict[str, Any]:
    """The typed values of a configuration as a scenario's tables (``simulation``, ``sensor``,
    ``wheels``, and lists for ``push``, ``wind``, ``load``): what :func:`build_config` takes."""
    loop = config.loop
    tables: dict[str, Any] = {
        "simulation": {
            k.name: getattr(loop if k.name in _LOOP_NAMES else config, k.name)
            for k in KEYS["simulation"]
        },
        "sensor": {k.name: getattr(loop.sensor, k.name) for k in KEYS["sensor"]},
        "wheels": {k.name: getattr(config.wheels, k.name) for k in KEYS["wheels"]},
        "ride": {k.name: getattr(config.ride, k.name) for k in KEYS["ride"]},
    }
    if loop.battery is not None:
        tables["battery"] = {k.name: getattr(loop.battery, k.name) for k in KEYS["battery"]}
    arrays = (config.pushes, config.winds, config.loads, config.faults)
    for name, items in zip(_ARRAYS, arrays, strict=True):
        tables[name] = [{k.name: getattr(item, k.name) for k in KEYS[name]} for item in items]
    return tables


def build_config(tables: dict[str, Any], current_limit_a: float | None = None) -> SimConfig:
    """The SimConfig of a scenario's tables (their keys already known to be valid).

    ``tables`` holds ``simulation``, ``sensor``, ``wheels``, ``battery`` (dicts) and ``push``,
    ``wind``, ``load``, ``faults`` (lists of dicts), each optional, as a file writes them. The
    values are checked in the file format's order (:data:`KEYS`), then by the configuration's
    own cross-checks. With a battery, ``supply_v`` defaults to its ``ocv_v``.
    """
    sensor = SensorConfig(**tables.get("sensor", {}))
    wheels = WheelParameters(**tables.get("wheels", {}))
    battery = BatteryConfig(**tables["battery"]) if tables.get("battery") else None
    ride = RideSettings(**tables.get("ride", {}))
    simulation = {
        k.name: k.check(_file_value(k, tables["simulation"][k.name]), f"simulation.{k.name}")
        for k in KEYS["simulation"]
        if k.name in tables.get("simulation", {})
    }
    if battery is not None:
        simulation.setdefault("supply_v", battery.ocv_v)
    loop = LoopSettings(
        **{k: v for k, v in simulation.items() if k in _LOOP_NAMES},
        sensor=sensor,
        current_limit_a=current_limit_a,
        battery=battery,
    )
    events = {name: [_EVENTS[name](**item) for item in tables.get(name, [])] for name in _ARRAYS}
    return SimConfig(
        **{k: v for k, v in simulation.items() if k not in _LOOP_NAMES},
        loop=loop,
        wheels=wheels,
        ride=ride,
        pushes=tuple(events["push"]),
        winds=tuple(events["wind"]),
        loads=tuple(events["load"]),
        faults=tuple(events["faults"]),
    )


def _config(raw: dict[str, Any], file: str | None, current_limit_a: float | None) -> SimConfig:
    """The SimConfig of a raw document (the sweep already applied)."""
    tables: dict[str, Any] = {
        name: read_table(raw.get(name, {}), KEYS[name], file, name)
        for name in _TABLES
        if name != "battery" or name in raw
    }
    for name in _ARRAYS:
        items = raw.get(name, [])
        if not isinstance(items, list):
            raise err(file, name, items, f"must be an array of tables, written [[{name}]]")
        tables[name] = [
            read_table(item, KEYS[name], file, f"{name}.{i}") for i, item in enumerate(items)
        ]
    try:  # the config validates itself; the error gains the file's name
        return build_config(tables, current_limit_a)
    except InputError as exc:
        raise in_file(exc, file) from None


def _set_path(raw: dict[str, Any], dotted: str, value: Any, file: str | None) -> None:
    """Set ``raw[table][index][key] = value`` for a sweep key; errors name ``sweep.key``."""
    parts = dotted.split(".")
    table = parts[0]
    if table in _TABLES and len(parts) == 2:
        if parts[1] not in [k.name for k in KEYS[table]]:
            raise err(file, "sweep.key", dotted, f"[{table}] has no key {parts[1]!r}")
        raw.setdefault(table, {})
        if not isinstance(raw[table], dict):
            raise err(file, table, raw[table], "must be a table")
        raw[table][parts[1]] = value
        return
    if table in _ARRAYS and len(parts) == 3:
        if parts[2] not in [k.name for k in KEYS[table]]:
            raise err(file, "sweep.key", dotted, f"[[{table}]] has no key {parts[2]!r}")
        items = raw.get(table, [])
        if not parts[1].isdigit() or not isinstance(items, list) or int(parts[1]) >= len(items):
            count = len(items) if isinstance(items, list) else 0
            raise err(
                file,
                "sweep.key",
                dotted,
                f"the file has {count} [[{table}]] table(s), indexed from 0",
            )
        if not isinstance(items[int(parts[1])], dict):
            raise err(file, f"{table}.{parts[1]}", items[int(parts[1])], "must be a table")
        items[int(parts[1])][parts[2]] = value
        return
    raise err(
        file,
        "sweep.key",
        dotted,
        "must be simulation.KEY, sensor.KEY, wheels.KEY, ride.KEY, battery.KEY, push.N.KEY, "
        "wind.N.KEY, load.N.KEY or faults.N.KEY",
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
    head = _head(raw, file)
    name = string(head.get("name", default_name), file, "scenario.name")
    if not name.strip():
        raise err(file, "scenario.name", name, "must not be empty")
    description = string(head.get("description", ""), file, "scenario.description")
    base = base_dir if base_dir is not None else Path(".")
    resolved = _controller_entries(head, file, base)
    params, params_path, current_limit = _bike(raw, head, file, base)
    config = _config(raw, file, current_limit)
    sweep_key, sweep_values, variants = _sweep(raw, file, current_limit, config)
    return Scenario(
        name=name,
        description=description,
        path=Path(file) if file else None,
        text=text,
        controllers=resolved,
        params=params,
        params_path=params_path,
        config=config,
        variants=variants,
        sweep_key=sweep_key,
        sweep_values=sweep_values,
        base_dir=base_dir,
        excitation=read_excitation(raw["excitation"], file) if "excitation" in raw else None,
    )


def _head(raw: Any, file: str | None) -> dict[str, Any]:
    """The ``[scenario]`` table, after the document's tables are checked."""
    if not isinstance(raw, dict):
        raise InputError("must be a TOML document", file=file)
    for key, value in raw.items():
        if key not in _TOP:
            raise err(file, key, value, f"unknown table or key (known: {', '.join(_TOP)})")
    if "scenario" not in raw:
        raise InputError(
            "missing the [scenario] table (name, description, controllers)",
            file=file,
            key="scenario",
        )
    return check_keys(raw["scenario"], _SCENARIO_KEYS, file, "scenario")


def _existing_file(entry: str, base: Path, what: str, file: str | None, key: str) -> Path:
    """``entry`` resolved against ``base``; it must be a file (``what``: "controller", ...)."""
    path = Path(entry) if Path(entry).is_absolute() else base / entry
    if not path.is_file():
        problem = f"is a folder, not a {what} file" if path.is_dir() else f"no such {what} file"
        raise err(file, key, entry, f"{problem} ({path})")
    return path


def _controller_entries(head: dict[str, Any], file: str | None, base: Path) -> tuple[str, ...]:
    """``scenario.controllers``: names as given, paths resolved against ``base``."""
    if "controllers" not in head:
        raise InputError(
            "missing (a list of controller names or paths)", file=file, key="scenario.controllers"
        )
    names = head["controllers"]
    if not isinstance(names, list) or not names:
        raise err(file, "scenario.controllers", names, "must be a non-empty list of names or paths")
    resolved: list[str] = []
    for i, entry in enumerate(names):
        entry = string(entry, file, f"scenario.controllers.{i}")
        p = Path(entry)
        if p.suffix == ".toml" or len(p.parts) > 1:
            key = f"scenario.controllers.{i}"
            resolved.append(str(_existing_file(entry, base, "controller", file, key)))
        else:
            resolved.append(entry)
    return tuple(resolved)


def _bike(
    raw: dict[str, Any], head: dict[str, Any], file: str | None, base: Path
) -> tuple[BikeParameters | None, Path | None, float | None]:
    """The bicycle (``params`` file, then the ``[bike]`` table over it), the parameter file and
    the driver's current limit [A]."""
    params = params_path = current_limit = None
    if "params" in head:
        entry = string(head["params"], file, "scenario.params")
        params_path = _existing_file(entry, base, "parameter", file, "scenario.params")
        params, current_limit = read_parameter_file(params_path)
    if "bike" in raw:  # [bike] keys override the parameter file (or Table I)
        params, limit = read_bike(raw["bike"], file=file, where="bike", base=params)
        current_limit = current_limit if limit is None else limit
    return params, params_path, current_limit


def _sweep(
    raw: dict[str, Any], file: str | None, current_limit: float | None, config: SimConfig
) -> tuple[str | None, tuple[Any, ...], tuple[Variant, ...]]:
    """The ``[sweep]``: its key, its values and one variant per value (or just ``config``)."""
    if "sweep" not in raw:
        return None, (), (Variant(config),)
    sweep = check_keys(raw["sweep"], _SWEEP_KEYS, file, "sweep")
    for key in _SWEEP_KEYS:
        if key not in sweep:
            raise InputError("missing (required)", file=file, key=f"sweep.{key}")
    sweep_key = string(sweep["key"], file, "sweep.key")
    values = sweep["values"]
    if not isinstance(values, list) or not values or len(values) > _MAX_SWEEP:
        raise err(file, "sweep.values", values, f"must be a list of 1 to {_MAX_SWEEP} values")
    built = []
    for value in values:
        variant_raw = copy.deepcopy(raw)
        _set_path(variant_raw, sweep_key, value, file)
        try:
            built.append(Variant(_config(variant_raw, file, current_limit), sweep_key, value))
        except InputError as exc:
            raise in_file(exc, file, suffix=" (a value of [sweep] values)") from None
    return sweep_key, tuple(values), tuple(built)
