"""Scenario files: parse and validate ``scenarios/*.toml`` into :class:`SimConfig` objects.

The format is documented in ``scenarios/README.md``; this module is its single implementation.
A file has these tables (all but ``[scenario]`` optional)::

    [scenario]      name, description, controllers = [...], params = "bike.toml"
    [simulation]    the scalar keys of SimConfig (duration_s, theta0_deg, supply_v, ...)
    [sensor]        the keys of SensorConfig
    [[push]]        one table per push (time_s, force_n, duration_s, height_m)
    [[wind]]        one table per wind interval (start_s, stop_s, force_n, height_m)
    [[load]]        one table per payload (mass_kg, height_m, add_s, remove_s, offset_m)
    [sweep]         key = "push.0.force_n", values = [...]: one run per value

Every problem is an :class:`~sbtwb_sim.errors.InputError` naming the file, the key (a dotted path
such as ``push.0.force_n``) and the value. ``supply_v = "unlimited"`` (or ``inf``) is the paper's
ideal actuator (``SimConfig.supply_v = None``).
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..paths import resolve_named_file, scenarios_dir
from ..plant import BikeParameters, load_parameters
from .config import LoadChange, Push, SensorConfig, SimConfig, Wind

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


@dataclass(frozen=True)
class Key:
    """One key of the scenario format: its type and its admissible range.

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
    choices: tuple[str, ...] = ()
    required: bool = False

    def range_text(self) -> str:
        """The admissible range in words, e.g. ``"> 0 and <= 600"``."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        parts = []

        def fmt(x: float) -> str:
            return str(int(x)) if self.kind == "int" else f"{x:g}"

        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {fmt(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {fmt(self.hi)}")
        text = " and ".join(parts)
        if self.kind == "supply":
            return f"{text}, or {UNLIMITED!r} / inf"
        return text

    def in_range(self, value: float) -> bool:
        """Whether a number lies inside the bounds."""
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return False
        return not (self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi))


_F = "float"
#: The keys of each table and their ranges (``scenarios/README.md`` documents the same).
KEYS: dict[str, tuple[Key, ...]] = {
    "simulation": (
        Key("duration_s", _F, 0.0, 3600.0, lo_open=True),
        Key("theta0_deg", _F, -90.0, 90.0, lo_open=True, hi_open=True),
        Key("loop_rate_hz", _F, 1.0, 100_000.0),
        Key("discretization", "choice", choices=("tustin", "zoh")),
        Key("physics_dt_s", _F, 0.0, 0.01, lo_open=True),
        Key("delay_samples", "int", 0, 1),
        Key("supply_v", "supply", 0.0, None, lo_open=True),
        Key("fall_limit_deg", _F, 0.0, 90.0, lo_open=True, hi_open=True),
        Key("settle_band_deg", _F, 0.0, 90.0, lo_open=True, hi_open=True),
        Key("settle_hold_s", _F, 0.0, 3600.0),
        Key("seed", "int", 0, 2**63 - 1),
    ),
    "sensor": (
        Key("model", "choice", choices=("ideal", "imu")),
        Key("gyro_noise_rad_s", _F, 0.0, 10.0),
        Key("gyro_bias_rad_s", _F, -10.0, 10.0),
        Key("accel_noise_m_s2", _F, 0.0, 100.0),
        Key("filter_time_constant_s", _F, 0.0, 100.0, lo_open=True),
        Key("encoder_ppr", "int", 1, 1_000_000),
        Key("imu_height_m", _F, 0.0, 2.0),
    ),
    "push": (
        Key("time_s", _F, 0.0, 3600.0, required=True),
        Key("force_n", _F, -10_000.0, 10_000.0, required=True),
        Key("duration_s", _F, 0.0, 3600.0, lo_open=True, required=True),
        Key("height_m", _F, 0.0, 5.0, required=True),
    ),
    "wind": (
        Key("start_s", _F, 0.0, 3600.0, required=True),
        Key("stop_s", _F, 0.0, 3600.0, lo_open=True, required=True),
        Key("force_n", _F, -10_000.0, 10_000.0, required=True),
        Key("height_m", _F, 0.0, 5.0, required=True),
    ),
    "load": (
        Key("mass_kg", _F, 0.0, 1000.0, lo_open=True, required=True),
        Key("height_m", _F, 0.0, 5.0, required=True),
        Key("add_s", _F, 0.0, 3600.0, required=True),
        Key("remove_s", "optional_float", 0.0, 3600.0, lo_open=True),
        Key("offset_m", _F, -5.0, 5.0),
    ),
}
_SCENARIO_KEYS = ("name", "description", "controllers", "params")
_SWEEP_KEYS = ("key", "values")
_ARRAYS = ("push", "wind", "load")  # arrays of tables: [[push]], [[wind]], [[load]]
_TOP = ("scenario", "simulation", "sensor", *_ARRAYS, "sweep")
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
        The bicycle of ``params = "file.toml"`` (None: the paper's Table I).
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
    try:
        text = path.read_text(encoding="utf-8")
        raw = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not valid TOML ({exc})", file=file) from None
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", file=file) from None
    return parse_scenario(raw, file=file, text=text, base_dir=path.parent, default_name=path.stem)


def _err(file: str | None, key: str, value: Any, message: str) -> InputError:
    return InputError(message, file=file, key=key, value=value, has_value=True)


def _check_before_end(file: str | None, key: str, time_s: float, duration_s: float) -> None:
    """An event's start ``time_s`` [s] must fall inside the run of ``duration_s`` [s]."""
    if time_s >= duration_s:
        raise _err(
            file, key, time_s, f"must be before the end of the run (duration_s = {duration_s:g})"
        )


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


def _value(spec: Key, value: Any, file: str | None, key: str) -> Any:
    """Type- and range-check one value; returns it converted (float, int, str or None)."""
    if spec.kind == "choice":
        if not isinstance(value, str) or value not in spec.choices:
            raise _err(file, key, value, f"must be {spec.range_text()}")
        return value
    if spec.kind == "supply" and isinstance(value, str):
        if value != UNLIMITED:
            raise _err(file, key, value, f"must be a number {spec.range_text()}")
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "an integer" if spec.kind == "int" else "a number"
        raise _err(file, key, value, f"must be {kind} ({spec.range_text()})")
    if spec.kind == "int":
        if not isinstance(value, int):
            raise _err(file, key, value, f"must be an integer ({spec.range_text()})")
        if not spec.in_range(value):
            raise _err(file, key, value, f"out of range: must be {spec.range_text()}")
        return int(value)
    number = float(value)
    if spec.kind == "supply" and number == math.inf:
        return None
    if not math.isfinite(number):
        raise _err(file, key, value, "must be finite")
    if not spec.in_range(number):
        raise _err(file, key, value, f"out of range: must be {spec.range_text()}")
    return number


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
        out[spec.name] = _value(spec, table[spec.name], file, key)
    return out


def _string(value: Any, file: str | None, key: str) -> str:
    if not isinstance(value, str):
        raise _err(file, key, value, "must be a string")
    return value


def _cross_checks(cfg: SimConfig, file: str | None) -> None:
    """Checks that involve two keys (each error names the key that has to change)."""
    if abs(cfg.theta0_deg) >= cfg.fall_limit_deg:
        raise _err(
            file,
            "simulation.theta0_deg",
            cfg.theta0_deg,
            f"|theta0| must be below fall_limit_deg = {cfg.fall_limit_deg:g}",
        )
    if cfg.settle_band_deg >= cfg.fall_limit_deg:
        raise _err(
            file,
            "simulation.settle_band_deg",
            cfg.settle_band_deg,
            f"must be below fall_limit_deg = {cfg.fall_limit_deg:g}",
        )
    if cfg.settle_hold_s > cfg.duration_s:
        raise _err(
            file,
            "simulation.settle_hold_s",
            cfg.settle_hold_s,
            f"must not exceed duration_s = {cfg.duration_s:g}",
        )
    period = 1.0 / cfg.loop_rate_hz
    ratio = period / cfg.physics_dt_s
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise _err(
            file,
            "simulation.physics_dt_s",
            cfg.physics_dt_s,
            f"must divide the loop period 1/loop_rate_hz = {period:g} s exactly",
        )
    for i, push in enumerate(cfg.pushes):
        _check_before_end(file, f"push.{i}.time_s", push.time_s, cfg.duration_s)
    for i, wind in enumerate(cfg.winds):
        if wind.stop_s <= wind.start_s:
            raise _err(
                file, f"wind.{i}.stop_s", wind.stop_s, f"must be after start_s = {wind.start_s:g}"
            )
        _check_before_end(file, f"wind.{i}.start_s", wind.start_s, cfg.duration_s)
    for i, load in enumerate(cfg.loads):
        _check_before_end(file, f"load.{i}.add_s", load.add_s, cfg.duration_s)
        if load.remove_s is not None and load.remove_s <= load.add_s:
            raise _err(
                file, f"load.{i}.remove_s", load.remove_s, f"must be after add_s = {load.add_s:g}"
            )


def _config(raw: dict[str, Any], file: str | None) -> SimConfig:
    """The SimConfig of a raw document (the sweep already applied)."""
    simulation = _table(raw.get("simulation", {}), KEYS["simulation"], file, "simulation")
    sensor = SensorConfig(**_table(raw.get("sensor", {}), KEYS["sensor"], file, "sensor"))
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
    cfg = SimConfig(
        **simulation,
        sensor=sensor,
        pushes=tuple(lists["push"]),
        winds=tuple(lists["wind"]),
        loads=tuple(lists["load"]),
    )
    _cross_checks(cfg, file)
    return cfg


def _set_path(raw: dict[str, Any], dotted: str, value: Any, file: str | None) -> None:
    """Set ``raw[table][index][key] = value`` for a sweep key; errors name ``sweep.key``."""
    parts = dotted.split(".")
    table = parts[0]
    if table in ("simulation", "sensor") and len(parts) == 2:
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
        "must be simulation.KEY, sensor.KEY, push.N.KEY, wind.N.KEY or load.N.KEY",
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
                raise _err(
                    file, f"scenario.controllers.{i}", entry, f"no such controller file ({p})"
                )
            resolved.append(str(p))
        else:
            resolved.append(entry)

    params = params_path = None
    if "params" in head:
        entry = _string(head["params"], file, "scenario.params")
        params_path = Path(entry) if Path(entry).is_absolute() else base / entry
        if not params_path.is_file():
            raise _err(file, "scenario.params", entry, f"no such parameter file ({params_path})")
        params = load_parameters(params_path)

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
