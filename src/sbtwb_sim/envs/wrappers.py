"""Action wrappers of ``sbtwb/Balance-v0``: a residual on a controller, and the voltage in volts.

:class:`ResidualAction`: the policy's action is added to a controller's command. The controller
(a shipped name from ``controllers/`` or a file, :func:`sbtwb_sim.controllers.load`) is
discretised at the loop rate and fed the observation's measured signals; with ``u_c`` its
command [V] and ``a`` the action, the environment gets ``clip(u_c / supply_v + a, -1, 1)``.
The controller's anti-windup conditions on that clip (``conditioning``).

:class:`RawVoltage`: the action is the voltage in volts, ``Box(-supply_v, supply_v)``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .. import controllers
from ..discrete import BatchController, discretize

__all__ = ["RawVoltage", "ResidualAction"]

_COLUMN = {"tilt": 0, "tilt_rate": 1, "wheel_speed": 2}


class ResidualAction(gym.ActionWrapper):
    """The action is a residual on ``controller``'s voltage (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        A ``sbtwb/Balance-v0`` environment.
    controller : str
        A controller's name or file.
    """

    def __init__(self, env: gym.Env, controller: str) -> None:
        super().__init__(env)
        options = env.unwrapped.options  # type: ignore[attr-defined]
        rate = options.base.loop.loop_rate_hz
        discrete = discretize(controllers.load(controller), rate, options.base.loop.discretization)
        self._bank = BatchController(discrete, ["conditioning"])
        self._supply = options.supply_v
        self._inputs = tuple(discrete.inputs)
        self._y = np.zeros((1, len(self._inputs)))
        self._bounds = np.array([-self._supply]), np.array([self._supply])
        self._obs = np.zeros(4)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the environment and the controller (at rest)."""
        self._bank.reset()
        obs, info = self.env.reset(**kwargs)
        self._obs = np.asarray(obs, dtype=float)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """One step with the residual ``action`` on the controller's command."""
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        self._obs = np.asarray(obs, dtype=float)
        return obs, reward, terminated, truncated, info

    def action(self, action: Any) -> np.ndarray:
        """The environment's action: the controller's command over the supply plus the
        residual, clipped to [-1, 1]."""
        for j, signal in enumerate(self._inputs):
            value = self._obs[_COLUMN.get(signal, 0)]
            self._y[0, j] = -value if signal == "tilt_error" else value
        residual = float(np.asarray(action, dtype=float).reshape(-1)[0]) * self._supply
        lo, hi = self._bounds
        u, _ = self._bank.step(self._y, lo - residual, hi - residual)
        total = (u[0] + residual) / self._supply
        return np.array([min(1.0, max(-1.0, total))])


class RawVoltage(gym.ActionWrapper):
    """The action is the motor voltage in volts, ``Box(-supply_v, supply_v, (1,))``."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._supply = env.unwrapped.options.supply_v  # type: ignore[attr-defined]
        self.action_space = gym.spaces.Box(-self._supply, self._supply, (1,), dtype=np.float64)

    def action(self, action: Any) -> np.ndarray:
        """Volts to the environment's fraction of the supply."""
        return np.asarray(action, dtype=np.float64).reshape(1) / self._supply
