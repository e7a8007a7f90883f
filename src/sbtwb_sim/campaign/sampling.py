"""Draw a campaign's samples and turn each one into a scenario configuration and a bicycle.

The sampler fills the unit hypercube, one dimension per distribution (``seed`` distributions
use none): scipy.stats.qmc's scrambled Sobol sequence, its Latin hypercube, or numpy's default
generator, all seeded with the campaign's seed. Each column is mapped through its distribution's
inverse CDF (:meth:`Distribution.from_unit`). Sample ``i`` of a campaign of ``n`` samples depends
only on the file, ``n`` and the seed, never on batches, workers or the scheduler.

Every sample goes through the scenario parser (the same checks as a scenario file) and, for
``bike.KEY``, through :class:`~sbtwb_sim.plant.BikeParameters`; a sample that fails is an
InputError naming the campaign file, the key and the value, raised before anything runs.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.stats import qmc

from ..errors import InputError
from ..plant import BIKE_KEYS, BikeParameters, bike_or_default
from ..settings import check_current_limit
from ..sim.config import SimConfig
from ..sim.scenario import build_config, config_tables
from .spec import Campaign, Distribution

__all__ = ["Samples", "draw", "unit_points"]


@dataclass(frozen=True)
class Samples:
    """The drawn samples of a campaign.

    Attributes
    ----------
    values : dict of str to list
        One list of ``n`` values per sampled key (the sample columns of ``runs.parquet``).
    configs : list of SimConfig
        The experiment of each sample.
    params : list of BikeParameters
        The bicycle of each sample.
    """

    values: dict[str, list[Any]]
    configs: list[SimConfig]
    params: list[BikeParameters]

    def __len__(self) -> int:
        return len(self.configs)


def unit_points(sampler: str, n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points of the unit hypercube ``[0, 1)^d`` (shape ``(n, d)``)."""
    if d == 0:
        return np.zeros((n, 0))
    if sampler == "random":
        return np.random.default_rng(seed).random((n, d))
    if sampler == "sobol":
        engine = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed))
        with warnings.catch_warnings():  # balance is best at powers of 2; any n is valid
            warnings.simplefilter("ignore", UserWarning)
            return engine.random(n)
    if sampler == "lhs":
        return qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(n)
    raise ValueError(f"unknown sampler {sampler!r}")


def _seeds(seed: int, position: int, n: int) -> list[int]:
    """Per-sample seeds in [0, 2^63): SeedSequence((seed, position, i)) for sample i."""
    out = []
    for i in range(n):
        state = np.random.SeedSequence((seed, position, i)).generate_state(1, np.uint64)[0]
        out.append(int(state >> np.uint64(1)))
    return out


def _values(campaign: Campaign, n: int) -> dict[str, list[Any]]:
    dims = sum(d.dims for d in campaign.distributions)
    u = unit_points(campaign.sampler, n, dims, campaign.seed)
    out: dict[str, list[Any]] = {}
    column = 0
    for position, dist in enumerate(campaign.distributions):
        if dist.kind == "seed":
            out[dist.key] = _seeds(campaign.seed, position, n)
        else:
            out[dist.key] = dist.from_unit(u[:, column])
            column += 1
    return out


def _assign(tables: dict[str, Any], key: str, value: Any) -> None:
    """Set a dotted scenario key (``simulation.K``, ``sensor.K``, ``push.N.K``, ...) in a
    configuration's tables (:func:`~sbtwb_sim.sim.scenario.config_tables`).

    Copy on write: the tables and lists on the key's path are replaced by copies before the
    value is set, so a shallow copy of the base tables can be changed without touching them.
    The key's form was checked by the spec; a missing ``[[push]]`` entry raises KeyError.
    """
    parts = key.split(".")
    if len(parts) == 2:
        table = dict(tables.get(parts[0], {}))
        table[parts[1]] = value
        tables[parts[0]] = table
        return
    items = tables.get(parts[0], [])
    index = int(parts[1])
    if not isinstance(items, list) or index >= len(items):
        raise KeyError(key)
    items = list(items)
    items[index] = {**items[index], parts[2]: value}
    tables[parts[0]] = items


class _Builder:
    """Builds (SimConfig, BikeParameters) for given key values over the base scenario's typed
    values, with the scenario file's checks."""

    def __init__(self, campaign: Campaign) -> None:
        scenario = campaign.scenario
        self.config = scenario.config
        self.tables = config_tables(scenario.config)
        self.params = bike_or_default(scenario.params)

    def build(self, values: dict[str, Any]) -> tuple[SimConfig, BikeParameters]:
        """Raises KeyError for a key absent from the base scenario, InputError for a bad value."""
        bike = {k[5:]: v for k, v in values.items() if k.startswith("bike.")}
        new_limit = "current_limit_a" in bike
        limit = bike.pop("current_limit_a", None)
        rest = {k: v for k, v in values.items() if not k.startswith("bike.")}
        if rest:
            tables = dict(self.tables)  # _assign copies what it changes
            for key, value in rest.items():
                _assign(tables, key, value)
            config = build_config(tables, self.config.loop.current_limit_a)
        else:
            config = self.config
        params = replace(self.params, **bike) if bike else self.params
        if new_limit:
            limit = check_current_limit(limit, key="current_limit_a")
            config = replace(config, loop=replace(config.loop, current_limit_a=limit))
        return config, params


def _rekey(campaign: Campaign, exc: InputError, where: str) -> InputError:
    key = exc.key
    if key in BIKE_KEYS:
        key = f"bike.{key}"
    return InputError(
        f"{exc.message} ({where})",
        file=campaign.file,
        key=key,
        value=exc.value,
        has_value=exc.has_value,
    )


def _check_support(campaign: Campaign, builder: _Builder) -> None:
    """Every distribution's bounds (or choices), one key at a time, must make a valid run."""
    for dist in campaign.distributions:
        if dist.kind == "seed":
            continue  # every seed in [0, 2^63) is valid
        if dist.kind == "choice":
            labels = [f"values.{i}" for i in range(len(dist.values))]
        else:
            labels = ["low", "high"]
        for label, value in zip(labels, dist.support(), strict=True):
            _try(campaign, builder, dist, label, value)


def _try(campaign: Campaign, builder: _Builder, dist: Distribution, label: str, value: Any) -> None:
    key = f"distributions.{dist.key}.{label}"
    try:
        builder.build({dist.key: value})
    except KeyError:
        table, index = dist.key.split(".")[:2]
        raise InputError(
            f"the base scenario {campaign.scenario.name!r} has no [[{table}]] entry {index} "
            "(indexed from 0)",
            file=campaign.file,
            key=f"distributions.{dist.key}",
        ) from None
    except InputError as exc:
        raise InputError(
            f"{exc.message} (as {exc.key})",
            file=campaign.file,
            key=key,
            value=value,
            has_value=True,
        ) from None


def draw(campaign: Campaign, n: int | None = None) -> Samples:
    """Draw ``n`` samples (default: the file's count) and check every one of them.

    Raises
    ------
    InputError
        A distribution whose bounds make an invalid scenario, or a sample whose combination of
        values does (e.g. a payload removed before it is put on); the message names the campaign
        file, the key, the value and the sample.
    """
    n = campaign.samples if n is None else n
    builder = _Builder(campaign)
    _check_support(campaign, builder)
    values = _values(campaign, n)
    configs: list[SimConfig] = []
    params: list[BikeParameters] = []
    keys = list(values)
    for i in range(n):
        row = {k: values[k][i] for k in keys}
        try:
            config, bike = builder.build(row)
        except InputError as exc:
            raise _rekey(campaign, exc, f"sample {i}: {row}") from None
        configs.append(config)
        params.append(bike)
    return Samples(values, configs, params)
