"""``sbtwb/Balance-v0``: balance one reaction-wheel bicycle, a Gymnasium environment.

The action is the motor voltage as a fraction of the supply, ``Box(-1, 1, (1,), float64)``: an
action ``a`` commands ``U = a * supply_v`` [V]; the loop then applies it as it applies a
controller's command (the drive's current-limit window, the loop's delay). An action outside
the box (or not finite) is refused with an :class:`~sbtwb_sim.errors.InputError` naming
``action``; wrap the environment in ``gymnasium.wrappers.ClipAction`` to clip instead.

The observation, ``float64`` (4,): the measured tilt theta [rad] (within +-pi), the measured
tilt rate [rad/s] (within +-50), the measured flywheel speed relative to the frame [rad/s]
(within 4 times the unloaded speed at the supply, ``4 supply_v / (a Ke)``; the gyro and the
encoder's estimate with the IMU sensor, the true values with the ideal one), and the voltage
applied over the last period [V] (within +-supply_v; 0 after a reset).
The reward, termination and truncation: :mod:`sbtwb_sim.envs.core` and ``docs/envs.md``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from ..errors import InputError
from .core import BalanceCore
from .options import BalanceOptions
from .render import Renderer

__all__ = ["BalanceEnv", "check_actions", "spaces"]


TILT_RATE_BOUND_RAD_S = 50.0
"""The observation's bound on the tilt rate [rad/s] (a fall from upright reaches about 11)."""


def spaces(options: BalanceOptions) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The observation and action spaces of one bicycle."""
    supply, params = options.supply_v, options.params
    no_load = supply / (params.a * params.Ke)  # the flywheel's speed at the supply, unloaded
    high = np.array([math.pi, TILT_RATE_BOUND_RAD_S, 4.0 * no_load, supply])
    observation = gym.spaces.Box(-high, high, dtype=np.float64)
    action = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)
    return observation, action


def check_actions(action: Any, size: int) -> np.ndarray:
    """The actions as a float array of ``size``; one outside [-1, 1] raises InputError."""
    if type(action) is np.ndarray and action.shape == (size,) and action.dtype == np.float64:
        if size == 1 and -1.0 <= action[0] <= 1.0:  # the common case, checked at once
            return action
        a = action
    else:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.size != size:
        raise InputError(f"must hold {size} value(s)", key="action", value=action)
    if not (a.max() <= 1.0 and a.min() >= -1.0):  # also refuses nan
        raise InputError(
            "must be finite and within the action space [-1, 1] (wrap the environment in "
            "gymnasium.wrappers.ClipAction to clip)",
            key="action",
            value=a.tolist(),
        )
    return a


class BalanceEnv(gym.Env):
    """One bicycle to balance (module docstring; options: ``docs/envs.md``).

    Parameters
    ----------
    render_mode : {None, "rgb_array", "rerun"}
        ``rgb_array``: ``render()`` returns the bicycle as an RGB image (needs an OpenGL
        backend for ``mujoco.Renderer``); ``rerun``: the episodes are written to ``rrd_path``.
    rrd_path : str, optional
        The recording's file (``render_mode="rerun"``; default: a new temporary file, its path
        in ``env.unwrapped.rrd_path``).
    **options
        :class:`~sbtwb_sim.envs.options.BalanceOptions`.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "rerun"], "render_fps": 50}

    def __init__(
        self, render_mode: str | None = None, rrd_path: str | None = None, **options: Any
    ) -> None:
        self.options = BalanceOptions.read(**options)
        self.observation_space, self.action_space = spaces(self.options)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError("unknown render mode (known: rgb_array, rerun)",
                             key="render_mode", value=render_mode)  # fmt: skip
        self.render_mode = render_mode
        self._renderer = Renderer(render_mode, rrd_path, self.options)
        self.rrd_path = self._renderer.rrd_path
        self.core = BalanceCore(self.options, 1, record=self._renderer.records)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode (its experiment drawn from the environment's generator)."""
        super().reset(seed=seed)
        if seed is not None:
            self.core.seed(0, seed)
        self._renderer.finish(self.core)
        self.core.reset(np.ones(1, dtype=bool))
        self._renderer.episode(self.core)
        return self.core.obs[0].copy(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One loop sample with the voltage ``action * supply_v``."""
        if self.core.stepper is None:
            raise InputError("call reset() before step()", key="action")
        a = check_actions(action, 1)
        reward, terminated, truncated = self.core.step(a * self.options.supply_v)
        self._renderer.sample(self.core)
        obs = self.core.obs[0].copy()
        return obs, float(reward[0]), bool(terminated[0]), bool(truncated[0]), {}

    def render(self) -> np.ndarray | None:
        """The current frame (``rgb_array``), or None."""
        return self._renderer.frame(self.core)

    def close(self) -> None:
        """Close the renderer and the recording."""
        self._renderer.close(self.core)
