"""The native vector environment of ``sbtwb/Balance-v0``: N bicycles in one MuJoCo model.

``gymnasium.make_vec("sbtwb/Balance-v0", num_envs=N, vectorization_mode="vector_entry_point")``.
Each sub-environment is a bicycle of one batched loop (:class:`~sbtwb_sim.envs.core.BalanceCore`),
with its own generator (``reset(seed=s)`` seeds sub-environment i with ``s + i``, a list of seeds
one each, as :class:`gymnasium.vector.SyncVectorEnv` does) and its own draw of the options'
domain randomisation at each of its resets.

Autoreset: Gymnasium's ``NEXT_STEP`` mode by default (``metadata["autoreset_mode"]``): the
step after a sub-environment terminated or was truncated resets it, ignoring its action, and
returns its first observation with reward 0 and both flags False. Each bicycle's episode is
then the same, to the bit, as that of a single environment given the same seed and actions.
``autoreset_mode="disabled"`` (``AutoresetMode.DISABLED``) resets nothing by itself: a done
sub-environment goes on being stepped (a fallen bicycle is put upright at rest by the loop)
until ``reset(options={"reset_mask": mask})``; what it returns then means nothing.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import InputError
from .balance import check_actions, spaces
from .core import BalanceCore
from .options import BalanceOptions

__all__ = ["BalanceVectorEnv"]


class BalanceVectorEnv(VectorEnv):
    """N bicycles to balance, stepped together (module docstring).

    Parameters
    ----------
    num_envs : int
        N.
    **options
        :class:`~sbtwb_sim.envs.options.BalanceOptions`; they must not depend on the time since
        the batch was built (the ideal sensor, no pushes, winds or loads).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self, num_envs: int = 1, autoreset_mode: str | AutoresetMode = "next_step", **options: Any
    ) -> None:
        options.pop("max_episode_steps", None)  # gymnasium's make_vec passes the spec's
        options.pop("render_mode", None)
        modes = {"next_step": AutoresetMode.NEXT_STEP, "disabled": AutoresetMode.DISABLED}
        name = getattr(autoreset_mode, "value", autoreset_mode)
        mode = modes.get(name.lower() if isinstance(name, str) else name)
        if mode is None:
            raise InputError("must be next_step or disabled", key="autoreset_mode",
                             value=autoreset_mode)  # fmt: skip
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self._autoreset = mode == AutoresetMode.NEXT_STEP
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise InputError("must be a positive integer", key="num_envs", value=num_envs)
        self.options = BalanceOptions.read(**options)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = spaces(self.options)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        self.core = BalanceCore(self.options, num_envs)
        self._done = np.zeros(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """New episodes for every sub-environment (``options={"reset_mask": mask}``: those)."""
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else seed
            if len(seeds) != self.num_envs:
                raise InputError(f"needs {self.num_envs} seeds", key="seed", value=seed)
            for i, s in enumerate(seeds):
                self.core.seed(i, s)
        mask = np.ones(self.num_envs, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
        self.core.reset(mask)
        self._done[mask] = False
        return self.core.obs.copy(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One loop sample of every bicycle (the sub-environments done last step are reset)."""
        core = self.core
        if core.stepper is None:
            raise InputError("call reset() before step()", key="actions")
        a = check_actions(actions, self.num_envs)
        done = self._done.copy()
        hold = None
        if not self._autoreset:
            done[:] = False
        if done.any():
            core.reset(done)
            hold = done
        rewards, terminated, truncated = core.step(a * self.options.supply_v, hold)
        if hold is not None:
            rewards[done], terminated[done], truncated[done] = 0.0, False, False
        self._done = terminated | truncated
        return core.obs.copy(), rewards, terminated, truncated, {}

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to free."""


def make_vector(num_envs: int = 1, **options: Any) -> gym.vector.VectorEnv:
    """The vector entry point of ``sbtwb/Balance-v0``."""
    return BalanceVectorEnv(num_envs=num_envs, **options)
