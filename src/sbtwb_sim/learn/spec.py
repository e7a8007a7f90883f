"""The spec of ``sbtwb learn`` (``docs/envs.md``, "sbtwb learn"): a TOML file, two tables.

``[learn]`` holds the search (Augmented Random Search's hyper-parameters, the seed, the budget);
``[env]`` the options of ``sbtwb/Balance-v0`` the policy is trained on (any option of
:class:`~sbtwb_sim.envs.options.BalanceOptions`; a relative scenario, campaign or parameter
file is relative to the spec).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import read_toml
from ..schema import Reader

__all__ = ["LearnSpec", "load_spec"]


@dataclass(frozen=True)
class LearnSpec:
    """A parsed learn spec.

    Attributes
    ----------
    path : Path
        The file.
    name : str
        The learned controller's name (default: the spec's stem).
    seed : int
        The seed of the search (directions, episodes).
    iterations : int
        ARS iterations at most.
    directions, top_directions : int
        Directions sampled per iteration (N) and the best ones used in the update (b <= N).
    episodes : int
        Episodes per direction and sign (the same initial states for every rollout of an
        iteration).
    step_size, noise : float
        ARS's step size alpha and exploration noise nu (in the policy's scaled units).
    time_budget_s : float
        Wall-clock budget [s]; the search stops after the iteration that passes it.
    observation_scale : tuple of float
        The scales of the measured tilt [rad], tilt rate [rad/s] and flywheel speed [rad/s]:
        the policy's action is ``clip(M (obs / scale), -1, 1)``.
    env : dict
        The environment's options.
    """

    path: Path
    name: str
    seed: int
    iterations: int
    directions: int
    top_directions: int
    episodes: int
    step_size: float
    noise: float
    time_budget_s: float
    observation_scale: tuple[float, ...]
    env: dict[str, Any] = field(default_factory=dict)


_FILE_KEYS = ("scenario", "campaign", "params")


def load_spec(path: str | Path) -> LearnSpec:
    """Read a learn spec.

    Raises
    ------
    InputError
        A missing or malformed file, an unknown key, a value out of range (file, key, value).
    """
    path = Path(path)
    file = str(path)
    _, doc = read_toml(path, "a learn spec (TOML, [learn] and [env] tables)")
    top = Reader(doc, file, "")
    learn = top.sub("learn")
    env_table = top.raw("env", {})
    top.done()
    if not isinstance(env_table, dict):
        raise InputError("must be a table", file=file, key="env", value=env_table)
    spec = LearnSpec(
        path=path,
        name=learn.string("name", path.stem),
        seed=learn.integer("seed", 0, lo=0),
        iterations=learn.integer("iterations", 200),
        directions=learn.integer("directions", 8),
        top_directions=learn.integer("top_directions", 4),
        episodes=learn.integer("episodes", 2),
        step_size=learn.number("step_size", 0.02),
        noise=learn.number("noise", 0.03),
        time_budget_s=learn.number("time_budget_s", 600.0),
        observation_scale=tuple(learn.numbers("observation_scale", (0.01, 0.1, 10.0))),
        env=_env_options(env_table, path),
    )
    learn.done()
    if spec.top_directions > spec.directions:
        raise InputError(f"must not exceed directions = {spec.directions}", file=file,
                         key="learn.top_directions", value=spec.top_directions)  # fmt: skip
    if len(spec.observation_scale) != 3:
        raise InputError(
            "needs 3 scales (tilt, tilt rate, flywheel speed)",
            file=file,
            key="learn.observation_scale",
            value=list(spec.observation_scale),
        )
    return spec


def _env_options(env: dict[str, Any], path: Path) -> dict[str, Any]:
    """The ``[env]`` table, its files relative to the spec and its lists as tuples."""
    out = dict(env)
    for key in _FILE_KEYS:
        value = out.get(key)
        if isinstance(value, str) and value.endswith(".toml") and not Path(value).is_absolute():
            out[key] = str(path.parent / value)
    if isinstance(out.get("initial_tilt_deg"), list):
        out["initial_tilt_deg"] = tuple(out["initial_tilt_deg"])
    return out
