"""Campaign files: parse and validate ``campaigns/*.toml`` (format: ``campaigns/README.md``).

A campaign is a base scenario, distributions over some of its keys (any scenario key such as
``push.0.force_n`` or a ``bike.KEY`` of :class:`~sbtwb_sim.plant.BikeParameters`), a number of
samples, a sampler, controllers and a seed. Every problem is an
:class:`~sbtwb_sim.errors.InputError` naming the file, the key and the value, as for scenarios.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import truncnorm

from .. import controllers
from ..errors import InputError
from ..fileio import read_toml
from ..paths import campaigns_dir, resolve_named_file
from ..plant import BIKE_KEYS
from ..schema import Reader, check_keys, err, is_number
from ..sim.override import with_params_file as scenario_with_params
from ..sim.scenario import KEYS, Scenario, load_scenario
from .uncertain import interval_bounds

__all__ = [
    "DISTRIBUTIONS",
    "SAMPLERS",
    "Campaign",
    "ControllerEntry",
    "Distribution",
    "campaigns_dir",
    "load_campaign",
    "with_params_file",
]

#: The samplers: scipy.stats.qmc's scrambled Sobol sequence, its Latin hypercube, or plain
#: pseudo-random numbers (numpy's default generator).
SAMPLERS = ("sobol", "lhs", "random")
#: The distribution kinds and the parameters each one takes (``dist`` is the kind).
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std", "low", "high"),
    "loguniform": ("low", "high"),
    "choice": ("values", "weights"),
    "seed": (),
}
_OPTIONAL = {"weights"}
_CAMPAIGN_KEYS = (
    "name",
    "description",
    "scenario",
    "controllers",
    "samples",
    "sampler",
    "seed",
    "batch_size",
    "worst",
)
_TOP = ("campaign", "distributions", "uncertain")
MAX_SAMPLES = 1_000_000


def _number(value: Any, file: str | None, key: str) -> float:
    if not is_number(value) or not math.isfinite(value):
        raise err(file, key, value, "must be a finite number")
    return float(value)


def _integer(head: Reader, name: str, default: Any, lo: int, hi: int) -> int:
    value = head.raw(name, default)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise err(head.file, head.key(name), value, f"must be an integer >= {lo} and <= {hi}")
    return int(value)


@dataclass(frozen=True)
class Distribution:
    """The distribution of one key over the samples.

    Attributes
    ----------
    key : str
        The dotted key: ``simulation.KEY``, ``sensor.KEY``, ``push.N.KEY``, ``wind.N.KEY``,
        ``load.N.KEY`` or ``bike.KEY``.
    kind : {"uniform", "normal", "loguniform", "choice", "seed"}
        ``normal`` is truncated to ``[low, high]``; ``seed`` gives every sample its own integer
        seed, derived from the campaign's seed and the sample's index (it uses no sampler
        dimension).
    low, high : float
        Bounds (uniform, loguniform, normal), in the key's unit.
    mean, std : float
        The normal's location and scale (before truncation).
    values : tuple
        The choices (``choice``).
    weights : tuple of float
        Their relative weights (``choice``; default equal).
    """

    key: str
    kind: str
    low: float = math.nan
    high: float = math.nan
    mean: float = math.nan
    std: float = math.nan
    values: tuple[Any, ...] = ()
    weights: tuple[float, ...] = ()

    @property
    def dims(self) -> int:
        """Sampler dimensions used: 0 for ``seed``, else 1."""
        return 0 if self.kind == "seed" else 1

    def support(self) -> list[Any]:
        """The extreme values a sample can take (the bounds, or every choice)."""
        if self.kind == "choice":
            return list(self.values)
        if self.kind == "seed":
            return []
        return [self.low, self.high]

    def from_unit(self, u: np.ndarray) -> list[Any]:
        """Map points ``u`` in [0, 1) of one sampler dimension to values (inverse CDF)."""
        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            x = self.low + u * (self.high - self.low)
        elif self.kind == "loguniform":
            x = np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        elif self.kind == "normal":
            a = (self.low - self.mean) / self.std
            b = (self.high - self.mean) / self.std
            x = truncnorm.ppf(u, a, b, loc=self.mean, scale=self.std)
        elif self.kind == "choice":
            w = np.asarray(self.weights or [1.0] * len(self.values), dtype=float)
            edges = np.cumsum(w) / np.sum(w)
            index = np.minimum(np.searchsorted(edges, u, side="right"), len(self.values) - 1)
            return [self.values[i] for i in index]
        else:
            raise ValueError(f"no unit mapping for {self.kind!r}")
        return np.clip(x, self.low, self.high).tolist()


@dataclass(frozen=True)
class ControllerEntry:
    """A controller of the campaign: its display name and where it comes from."""

    name: str
    entry: str


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign file.

    Attributes
    ----------
    name, description : str
        From ``[campaign]`` (the name defaults to the file's stem).
    path : Path or None
        The file.
    text : str
        Its content, verbatim.
    scenario : Scenario
        The base scenario.
    controllers : tuple of ControllerEntry
        The controllers (default: the base scenario's).
    samples : int
        Number of samples (``sbtwb campaign --samples`` overrides it).
    sampler : {"sobol", "lhs", "random"}
        How the unit hypercube is filled.
    seed : int
        Seed of the sampler and of the per-sample seeds.
    batch_size : int
        Runs per batch (per task of the process pool or Dask).
    worst : int
        Worst runs per controller re-simulated into the recording.
    distributions : tuple of Distribution
        In file order, then those of ``[uncertain] from_params`` (uniform over the file's
        intervals, for the keys ``[distributions]`` does not give).
    from_params : Path or None
        The parameter file of ``[uncertain] from_params``.
    """

    name: str
    description: str
    path: Path | None
    text: str
    scenario: Scenario
    controllers: tuple[ControllerEntry, ...]
    samples: int
    sampler: str
    seed: int
    batch_size: int
    worst: int
    distributions: tuple[Distribution, ...]
    from_params: Path | None = None

    @property
    def file(self) -> str | None:
        """The file name for error messages."""
        return str(self.path) if self.path else None

    @property
    def keys(self) -> tuple[str, ...]:
        """The sampled keys, in file order (the sample columns of ``runs.parquet``)."""
        return tuple(d.key for d in self.distributions)


def _flatten(table: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """``{"bike": {"m1": {...}}}`` and ``{"bike.m1": {...}}`` both give ``("bike.m1", {...})``."""
    out = []
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and "dist" not in value:
            out.extend(_flatten(value, dotted + "."))
        else:
            out.append((dotted, value))
    return out


def key_kind(key: str, file: str | None, where: str) -> str:
    """The value kind of a dotted scenario or bike key (``float``, ``int``, ``choice``, ...).

    Raises InputError (naming ``where``) for a key no scenario or bike table has.
    """
    parts = key.split(".")
    table = parts[0]
    if table == "bike" and len(parts) == 2:
        if parts[1] not in BIKE_KEYS:
            raise err(
                file, where, key, f"[bike] has no key {parts[1]!r} (known: {', '.join(BIKE_KEYS)})"
            )
        return "float"
    name = None
    if table in ("simulation", "sensor", "battery") and len(parts) == 2:
        name = parts[1]
    elif table in ("push", "wind", "load", "faults") and len(parts) == 3 and parts[1].isdigit():
        name = parts[2]
    if name is None or table not in KEYS:
        raise err(
            file,
            where,
            key,
            "must be simulation.KEY, sensor.KEY, battery.KEY, push.N.KEY, wind.N.KEY, load.N.KEY, "
            "faults.N.KEY or bike.KEY",
        )
    for spec in KEYS[table]:
        if spec.name == name:
            return spec.kind
    known = ", ".join(k.name for k in KEYS[table])
    raise err(file, where, key, f"[{table}] has no key {name!r} (known: {known})")


def _distribution(key: str, raw: Any, file: str | None) -> Distribution:
    where = f"distributions.{key}"
    if not isinstance(raw, dict):
        raise err(
            file, where, raw, "must be a table such as { dist = 'uniform', low = 0, high = 1 }"
        )
    kind = raw.get("dist")
    if kind not in DISTRIBUTIONS:
        raise err(file, f"{where}.dist", kind, f"must be one of {', '.join(DISTRIBUTIONS)}")
    allowed = DISTRIBUTIONS[kind]
    for name, value in raw.items():
        if name != "dist" and name not in allowed:
            known = ", ".join(allowed) or "no other key"
            raise err(file, f"{where}.{name}", value, f"unknown key for dist = {kind!r} ({known})")
    for name in allowed:
        if name not in raw and name not in _OPTIONAL:
            raise InputError(
                f"missing (required for dist = {kind!r})", file=file, key=f"{where}.{name}"
            )
    value_kind = key_kind(key, file, where)
    if value_kind in ("int", "choice") and kind not in ("choice", "seed"):
        raise err(
            file, f"{where}.dist", kind, "an integer or text key takes dist = 'choice' or 'seed'"
        )
    if kind == "seed":
        if value_kind != "int":
            raise err(file, f"{where}.dist", kind, "dist = 'seed' is for integer keys")
        return Distribution(key, kind)
    if kind == "choice":
        values = raw["values"]
        if not isinstance(values, list) or not values:
            raise err(file, f"{where}.values", values, "must be a non-empty list")
        weights: tuple[float, ...] = ()
        if "weights" in raw:
            w = raw["weights"]
            ok = isinstance(w, list) and len(w) == len(values)
            if not ok:
                raise err(file, f"{where}.weights", w, "must be a list as long as values")
            weights = tuple(_number(x, file, f"{where}.weights") for x in w)
            if any(x < 0 for x in weights) or sum(weights) <= 0:
                raise err(file, f"{where}.weights", w, "must be >= 0 with a positive sum")
        return Distribution(key, kind, values=tuple(values), weights=weights)
    nums = {name: _number(raw[name], file, f"{where}.{name}") for name in allowed}
    if not nums["low"] < nums["high"]:
        raise err(file, f"{where}.high", raw["high"], f"must be above low = {nums['low']:g}")
    if kind == "loguniform" and nums["low"] <= 0:
        raise err(file, f"{where}.low", raw["low"], "must be > 0 for dist = 'loguniform'")
    if kind == "normal" and nums["std"] <= 0:
        raise err(file, f"{where}.std", raw["std"], "must be > 0")
    return Distribution(key, kind, **nums)


def resolve_campaign_path(name_or_path: str | Path) -> Path:
    """``campaigns/NAME.toml`` for a bare name, else the path itself (which must exist)."""
    return resolve_named_file(name_or_path, campaigns_dir(), "campaign")


def _controllers(
    raw: Any, scenario: Scenario, file: str | None, base: Path
) -> tuple[ControllerEntry, ...]:
    if raw is None:
        entries = [
            (e, f"scenario {scenario.name}: scenario.controllers.{i}", False)
            for i, e in enumerate(scenario.controllers)
        ]
    else:
        if not isinstance(raw, list) or not raw:
            raise err(
                file, "campaign.controllers", raw, "must be a non-empty list of names or paths"
            )
        entries = []
        for i, entry in enumerate(raw):
            if not isinstance(entry, str):
                raise err(file, f"campaign.controllers.{i}", entry, "must be a string")
            p = Path(entry)
            if (p.suffix == ".toml" or len(p.parts) > 1) and not p.is_absolute():
                entry = str(base / p)
            entries.append((entry, f"campaign.controllers.{i}", True))
    out: list[ControllerEntry] = []
    seen: set[str] = set()
    for entry, where, own in entries:
        try:
            spec = controllers.load_spec(entry)
        except InputError as exc:
            if exc.file is not None and Path(exc.file).is_file():
                raise  # the controller file itself is bad: its own message
            raise InputError(
                exc.message, file=file if own else exc.file, key=where, value=entry
            ) from None
        if spec.name in seen:
            raise err(file, "campaign.controllers", spec.name, "a controller is listed twice")
        seen.add(spec.name)
        out.append(ControllerEntry(spec.name, entry))
    return tuple(out)


def parse_campaign(
    raw: Any,
    *,
    file: str | None = None,
    text: str = "",
    base_dir: Path | None = None,
    default_name: str = "campaign",
) -> Campaign:
    """Validate a campaign document (the parsed TOML) into a :class:`Campaign`.

    Only the file's own keys are checked here; :func:`sbtwb_sim.campaign.sampling.draw` checks
    every sample's configuration (and the support of every distribution) through the scenario
    parser before anything is simulated.
    """
    head = _head(raw, file)
    base = base_dir if base_dir is not None else Path(".")
    name = head.raw("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise err(file, "campaign.name", name, "must be a non-empty string")
    description = head.raw("description", "")
    if not isinstance(description, str):
        raise err(file, "campaign.description", description, "must be a string")
    scenario = _base_scenario(head, file, base)
    if not head.has("samples"):
        raise InputError("missing (the number of samples)", file=file, key="campaign.samples")
    samples = _integer(head, "samples", None, 1, MAX_SAMPLES)
    sampler = head.raw("sampler", "sobol")
    if sampler not in SAMPLERS:
        raise err(file, "campaign.sampler", sampler, f"must be one of {', '.join(SAMPLERS)}")
    seed = _integer(head, "seed", 0, 0, 2**63 - 1)
    batch_size = _integer(head, "batch_size", 256, 1, 100_000)
    worst = _integer(head, "worst", 2, 0, 50)
    controllers = _controllers(head.raw("controllers"), scenario, file, base)
    table = raw.get("distributions", {})
    if not isinstance(table, dict):
        raise err(file, "distributions", table, "must be a table")
    dists = [_distribution(key, value, file) for key, value in _flatten(table)]
    from_params = None
    if "uncertain" in raw:
        from_params, bounds = interval_bounds(raw["uncertain"], file, base)
        given = {d.key for d in dists}  # [distributions] keeps its own choice for a key
        dists += [
            Distribution(k, "uniform", lo, hi) for k, (lo, hi) in bounds.items() if k not in given
        ]
    return Campaign(
        name=name,
        description=description,
        path=Path(file) if file else None,
        text=text,
        scenario=scenario,
        controllers=controllers,
        samples=samples,
        sampler=sampler,
        seed=seed,
        batch_size=batch_size,
        worst=worst,
        distributions=tuple(dists),
        from_params=from_params,
    )


def _head(raw: Any, file: str | None) -> Reader:
    """The ``[campaign]`` table, after the document's tables and the table's keys are checked."""
    if not isinstance(raw, dict):
        raise InputError("must be a TOML document", file=file)
    if "campaign" not in raw and "scenario" in raw:
        raise InputError(
            "is a scenario file, not a campaign file (a campaign names its scenario in "
            "[campaign] scenario = ..., see campaigns/README.md)",
            file=file,
        )
    for key, value in raw.items():
        if key not in _TOP:
            known = f"(known: {', '.join(_TOP)})"
            if isinstance(value, dict):  # a table: its name, not its whole content
                raise InputError(f"unknown table {known}", file=file, key=f"[{key}]")
            raise err(file, key, value, f"unknown table or key {known}")
    if "campaign" not in raw:
        raise InputError("missing the [campaign] table", file=file, key="campaign")
    return Reader(check_keys(raw["campaign"], _CAMPAIGN_KEYS, file, "campaign"), file, "campaign")


def _base_scenario(head: Reader, file: str | None, base: Path) -> Scenario:
    """``campaign.scenario``: a scenario without a ``[sweep]``, by name or by path."""
    if not head.has("scenario"):
        raise InputError("missing (a scenario name or path)", file=file, key="campaign.scenario")
    entry = head.raw("scenario")
    if not isinstance(entry, str):
        raise err(file, "campaign.scenario", entry, "must be a string")
    p = Path(entry)
    if (p.suffix == ".toml" or len(p.parts) > 1) and not p.is_absolute():
        p = base / p
    try:
        scenario = load_scenario(p if p.suffix == ".toml" or len(p.parts) > 1 else entry)
    except InputError as exc:
        if exc.file is not None and Path(exc.file).is_file():
            raise  # the scenario file itself is bad: its own message
        raise InputError(exc.message, file=file, key="campaign.scenario", value=entry) from None
    if scenario.sweep_key is not None:
        raise err(file, "campaign.scenario", entry, "must be a scenario without a [sweep]")
    return scenario


def load_campaign(name_or_path: str | Path) -> Campaign:
    """Read and validate a campaign file (by name from ``campaigns/`` or by path).

    Raises
    ------
    InputError
        A missing file, invalid TOML, an unknown key, a wrong type or an impossible value; the
        message names the file, the dotted key and the value.
    """
    path = resolve_campaign_path(name_or_path)
    file = str(path)
    text, raw = read_toml(path, "a campaign file")
    return parse_campaign(raw, file=file, text=text, base_dir=path.parent, default_name=path.stem)


def available() -> Sequence[str]:
    """Names of the shipped campaign files."""
    return sorted(p.stem for p in campaigns_dir().glob("*.toml"))


def with_controllers(campaign: Campaign, entries: Sequence[str]) -> Campaign:
    """The campaign with its controllers replaced (``sbtwb campaign --controller``).

    Raises InputError naming ``--controller`` for an unknown name or a missing file.
    """
    try:
        chosen = _controllers(list(entries), campaign.scenario, None, Path("."))
    except InputError as exc:
        if exc.file is not None:
            raise
        raise InputError(exc.message, key="--controller", value=exc.value) from None
    return replace(campaign, controllers=chosen)


def with_params_file(campaign: Campaign, path: str | Path) -> Campaign:
    """The campaign on the bicycle of the parameter file ``path`` (``sbtwb campaign --params``).

    The file replaces the base scenario's ``[scenario] params``; the base scenario's own
    ``[bike]`` keys still override it, and the sampled ``bike.KEY`` override both.

    Raises InputError naming ``params`` for a missing file, else the file, its key and value.
    """
    if not Path(path).exists():
        raise InputError("no such file", key="params", value=str(path))
    return replace(campaign, scenario=scenario_with_params(campaign.scenario, path))
