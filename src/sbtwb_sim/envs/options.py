"""The options of ``sbtwb/Balance-v0`` (``gymnasium.make(..., **options)``), checked in one place.

:class:`BalanceOptions` reads the keyword arguments, checks each one (an
:class:`~sbtwb_sim.errors.InputError` naming the option and its value) and draws the experiment
of one episode (:meth:`BalanceOptions.draw`): the base scenario (a scenario file, a campaign's
base scenario, or the default experiment), the loop settings over it, the bicycle (a parameter
file, or a campaign's draw for domain randomisation) and the initial tilt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..campaign.sampling import _Builder
from ..campaign.spec import Campaign, load_campaign
from ..errors import InputError
from ..plant import BikeParameters, bike_or_default, read_parameter_file
from ..settings import MODEL_KIND_NAMES, SUPPLY_V, LoopSettings
from ..sim.config import SimConfig
from ..sim.scenario import load_scenario

__all__ = ["SEED_LIMIT", "BalanceOptions"]

SEED_LIMIT = 2**63 - 1
"""Seeds drawn for an episode (sensor noise, a campaign's ``seed`` keys) lie in [0, SEED_LIMIT)."""

_LOOP_FIELDS = tuple(f.name for f in fields(LoopSettings))


def _number(name: str, value: Any, lo: float, hi: float = math.inf) -> float:
    """A real number in (lo, hi] (the option ``name``)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError("must be a number", key=name, value=value)
    if not (lo < value <= hi) or not math.isfinite(value):
        raise InputError(f"must be in ({lo:g}, {hi:g}]", key=name, value=value)
    return float(value)


def _tilt_range(value: Any) -> tuple[float, float]:
    """The initial tilt's uniform range [deg]: a number (fixed) or (low, high)."""
    name = "initial_tilt_deg"
    if isinstance(value, int | float) and not isinstance(value, bool):
        low = high = _number(name, value, -90.0, 90.0)
    elif isinstance(value, tuple | list) and len(value) == 2:
        low, high = (_number(name, v, -90.0, 90.0) for v in value)
    else:
        raise InputError("must be a number or (low, high) in degrees", key=name, value=value)
    if low > high or max(abs(low), abs(high)) >= 90.0:
        raise InputError("needs low <= high inside (-90, 90)", key=name, value=value)
    return low, high


@dataclass(frozen=True)
class BalanceOptions:
    """The checked options of the environment (``docs/envs.md`` lists them with their defaults).

    Attributes
    ----------
    base : SimConfig
        The experiment every episode starts from (scenario, model kind and loop settings
        applied; its duration the episode length).
    params : BikeParameters
        The bicycle when no campaign draws one.
    campaign : Campaign or None
        Domain randomisation: its distributions are drawn at each reset.
    episode_samples : int
        Loop samples (steps) of an episode before truncation.
    tilt_range_deg : tuple of float
        The initial tilt's uniform range [deg].
    supply_v : float
        The voltage an action of 1 stands for [V] (the loop's supply; 15 V when unlimited).
    effort_weight, wheel_weight : float
        The reward's weights (``docs/envs.md``).
    wheel_speed_ref_rad_s : float
        The flywheel speed that costs ``wheel_weight`` per step [rad/s].
    """

    base: SimConfig
    params: BikeParameters
    campaign: Campaign | None
    episode_samples: int
    tilt_range_deg: tuple[float, float]
    supply_v: float
    effort_weight: float
    wheel_weight: float
    wheel_speed_ref_rad_s: float

    @classmethod
    def read(cls, **options: Any) -> BalanceOptions:
        """The options of ``gymnasium.make`` (unknown ones raise InputError)."""
        known = {
            "model", "scenario", "campaign", "params", "loop", "episode_s", "initial_tilt_deg",
            "fall_limit_deg", "effort_weight", "wheel_weight", "wheel_speed_ref_rad_s",
        }  # fmt: skip
        for name in options:
            if name not in known:
                raise InputError(f"unknown option (known: {', '.join(sorted(known))})", key=name)
        config, params, campaign = _base(options)
        episode_s = _number("episode_s", options.get("episode_s", 5.0), 0.0, 3600.0)
        config = _configured(config, options, episode_s)
        rate = config.loop.loop_rate_hz
        # two periods beyond the episode: the loop's own end never comes first
        config = replace(config, duration_s=episode_s + 2.0 / rate)
        supply = config.loop.supply_v if config.loop.supply_v is not None else SUPPLY_V
        tilt = _tilt_range(options.get("initial_tilt_deg", (-5.0, 5.0)))
        if max(abs(t) for t in tilt) >= config.fall_limit_deg:
            raise InputError(
                f"must stay below the fall limit {config.fall_limit_deg:g} deg",
                key="initial_tilt_deg",
                value=options.get("initial_tilt_deg"),
            )
        return cls(
            base=config,
            params=params,
            campaign=campaign,
            episode_samples=max(1, round(episode_s * rate)),
            tilt_range_deg=tilt,
            supply_v=supply,
            effort_weight=_number("effort_weight", options.get("effort_weight", 0.05), -1e-300),
            wheel_weight=_number("wheel_weight", options.get("wheel_weight", 0.01), -1e-300),
            wheel_speed_ref_rad_s=_number(
                "wheel_speed_ref_rad_s", options.get("wheel_speed_ref_rad_s", 100.0), 0.0
            ),
        )

    @property
    def fall_limit_rad(self) -> float:
        """The fall limit on ``|theta|`` [rad]: the episode terminates beyond it."""
        return math.radians(self.base.fall_limit_deg)

    @property
    def vector_safe(self) -> bool:
        """Nothing of an episode depends on the time since the batch was built: the ideal
        sensor and no scheduled disturbance (what a native vector environment needs)."""
        base = self.base
        timed = base.pushes or base.winds or base.loads or base.loop.sensor.model != "ideal"
        if self.campaign is not None:
            keys = [d.key for d in self.campaign.distributions]
            timed = timed or any(k.startswith(("sensor.", "simulation.sensor")) for k in keys)
        return not timed

    def draw(self, rng: np.random.Generator) -> tuple[SimConfig, BikeParameters]:
        """One episode's experiment and bicycle, drawn from ``rng`` (always in the same order:
        the campaign's distributions, the initial tilt, the noise seed)."""
        config, params = self.base, self.params
        if self.campaign is not None:
            values: dict[str, Any] = {}
            for dist in self.campaign.distributions:
                if dist.kind == "seed":
                    values[dist.key] = int(rng.integers(SEED_LIMIT))
                else:
                    values[dist.key] = dist.from_unit(rng.random(1))[0]
            drawn, params = _Builder(self.campaign).build(values)
            base = self.base
            config = replace(
                drawn,
                duration_s=base.duration_s,
                settle_hold_s=base.settle_hold_s,
                loop=base.loop,
                fall_limit_deg=base.fall_limit_deg,
            )
        low, high = self.tilt_range_deg
        theta0 = float(rng.uniform(low, high)) if high > low else low
        seed = int(rng.integers(SEED_LIMIT))
        return replace(config, theta0_deg=theta0, seed=seed), params


def _base(options: dict[str, Any]) -> tuple[SimConfig, BikeParameters, Campaign | None]:
    """The base experiment, bicycle and campaign of the options."""
    scenario_name, campaign_name = options.get("scenario"), options.get("campaign")
    if scenario_name is not None and campaign_name is not None:
        raise InputError("give a scenario or a campaign (its own base scenario), not both",
                         key="campaign", value=campaign_name)  # fmt: skip
    campaign = None
    params: BikeParameters | None = None
    if campaign_name is not None:
        campaign = _named("campaign", campaign_name, load_campaign)
        config, params = campaign.scenario.config, campaign.scenario.params
    elif scenario_name is not None:
        scenario = _named("scenario", scenario_name, load_scenario)
        config, params = scenario.config, scenario.params
    else:
        config = SimConfig()
    if options.get("params") is not None:
        params, limit = _named("params", options["params"], read_parameter_file)
        if limit is not None:
            config = replace(config, loop=replace(config.loop, current_limit_a=limit))
    return config, bike_or_default(params), campaign


def _named(option: str, value: Any, loader: Any) -> Any:
    """``loader(value)``; a bad name or file is an InputError naming the option."""
    if not isinstance(value, str) or not value:
        raise InputError("must be a name or a path", key=option, value=value)
    try:
        return loader(value)
    except InputError as exc:
        if exc.file is not None and exc.key is not None:
            raise  # a key of the named file: the file and the key say it
        raise InputError(exc.message, key=option, value=value) from None


def _configured(config: SimConfig, options: dict[str, Any], episode_s: float) -> SimConfig:
    """The base experiment with the model kind, the loop settings, the fall limit and the
    episode length of the options."""
    loop = options.get("loop") or {}
    if isinstance(loop, LoopSettings):
        loop = {f: getattr(loop, f) for f in _LOOP_FIELDS}
    if not isinstance(loop, dict):
        raise InputError("must be a dict of loop settings or a LoopSettings", key="loop")
    for name in loop:
        if name not in _LOOP_FIELDS:
            raise InputError(f"unknown loop setting (known: {', '.join(_LOOP_FIELDS)})",
                             key=f"loop.{name}")  # fmt: skip
    model = options.get("model")
    if model is not None:
        if model not in MODEL_KIND_NAMES:
            raise InputError(f"unknown model kind (known: {', '.join(MODEL_KIND_NAMES)})",
                             key="model", value=model)  # fmt: skip
        loop = {**loop, "model": model}
    try:
        settings = replace(config.loop, **loop)
    except InputError as exc:
        key = str(exc.key).rsplit(".", 1)[-1]
        raise InputError(exc.message, key=f"loop.{key}", value=exc.value) from None
    hold = min(config.settle_hold_s, episode_s)
    config = replace(config, loop=settings, duration_s=episode_s, settle_hold_s=hold)
    fall = options.get("fall_limit_deg")
    if fall is not None:
        config = replace(config, fall_limit_deg=_number("fall_limit_deg", fall, 0.0, 89.999))
    return config
