"""N balancing episodes on one batched loop: what the single and the vector environment share.

:class:`BalanceCore` drives the loop's :class:`~sbtwb_sim.loop.kernel.Stepper` (one MuJoCo model
of N bicycles, :func:`~sbtwb_sim.loop.kernel.open_loop`) with the policy's voltages. One
``step`` is one loop sample: the voltages are applied (the drive's bounds, the loop's delay),
the physics runs one period, the bicycles are measured again.

A reset of some episodes draws their experiments (:meth:`BalanceOptions.draw`, each from its
own generator) and builds the loop again for all N bicycles; the bicycles that go on take their
state from the old model (:meth:`~sbtwb_sim.loop.bicycles.Bicycles.adopt`), so each bicycle's
run is the same whatever the others do. The new loop's sample counter starts at 0; nothing of
an episode may depend on it except with N = 1 (:attr:`BalanceOptions.vector_safe`).
"""

from __future__ import annotations

import copy

import numpy as np

from ..errors import InputError
from ..loop.kernel import Stepper, open_loop
from ..loop.plan import group_key, plan_group
from ..plant import BikeParameters
from ..sim.config import SimConfig
from .options import BalanceOptions

__all__ = ["INPUTS", "BalanceCore"]

INPUTS = ("tilt", "tilt_rate", "wheel_speed")
"""The measured signals of the observation, in order (then the last applied voltage)."""


class BalanceCore:
    """N episodes of ``sbtwb/Balance-v0`` (module docstring).

    Parameters
    ----------
    options : BalanceOptions
        The environment's options.
    size : int
        The number of bicycles N.
    record : bool
        Keep the body poses of the recorded samples (for a Rerun recording).

    Attributes
    ----------
    obs : ndarray, shape (N, 4)
        The observations: measured theta [rad], theta_dot [rad/s], phi_dot [rad/s], the
        voltage applied over the last period [V].
    steps : ndarray of int
        Steps of each episode so far.
    configs, params : list
        Each bicycle's experiment and parameters of its current episode.
    """

    def __init__(self, options: BalanceOptions, size: int, record: bool = False) -> None:
        if size > 1 and not options.vector_safe:
            raise InputError(
                "a vector environment needs the ideal sensor and no pushes, winds or loads "
                "(use gymnasium's SyncVectorEnv for those)",
                key="scenario",
            )
        self.options, self.size, self.record = options, size, record
        self.rngs = [np.random.default_rng() for _ in range(size)]
        self.configs: list[SimConfig] = [options.base] * size
        self.params: list[BikeParameters] = [options.params] * size
        self.stepper: Stepper | None = None
        self.sample = 0  # the stepper's sample counter
        self.steps = np.zeros(size, dtype=np.int64)
        self.obs = np.zeros((size, len(INPUTS) + 1))
        self.fall_rad = options.fall_limit_rad
        # the reward's terms as products: r = 1 - (k_t theta)^2 - (k_u U)^2 - (k_w phi_dot)^2
        self._tilt_scale = 1.0 / self.fall_rad
        self._effort_scale = np.sqrt(options.effort_weight) / options.supply_v
        self._wheel_scale = np.sqrt(options.wheel_weight) / options.wheel_speed_ref_rad_s
        self._wheel_dof: np.ndarray | slice = np.zeros(0, dtype=np.intp)
        self._start: object = None

    def seed(self, row: int, seed: int | None) -> None:
        """A new generator for one bicycle's draws (``numpy.random.default_rng(seed)``)."""
        self.rngs[row] = np.random.default_rng(seed)

    def reset(self, rows: np.ndarray) -> None:
        """New episodes for the bicycles ``rows`` (a boolean mask); the others go on."""
        for i in np.flatnonzero(rows):
            self.configs[i], self.params[i] = self.options.draw(self.rngs[i])
        keys = {group_key(c, p) for c, p in zip(self.configs, self.params, strict=True)}
        if len(keys) > 1:
            raise InputError(
                "the drawn bicycles cannot share one model (the model kind, rates and gravity "
                "must not be randomised)",
                key="campaign",
            )
        stepper = open_loop(plan_group(self.configs, self.params), INPUTS, self.record)
        old, keep = self.stepper, ~rows
        if old is not None and keep.any():
            stepper.physics.adopt(old.physics.data, keep)
            stepper.previous[keep] = old.previous[keep]
            stepper.applied[keep] = old.applied[keep]
        self.stepper, self.sample = stepper, 0
        self._wheel_dof = stepper.physics.wheel_speeds
        self.steps[rows] = 0
        self._start = copy.copy(stepper.physics.data)  # for step(hold=...)
        self._observe()

    def _observe(self) -> None:
        stepper = self.stepper
        assert stepper is not None
        stepper.measure(self.sample)
        self.obs[:, : len(INPUTS)] = stepper.signals
        self.obs[:, len(INPUTS)] = stepper.applied

    def step(
        self, volts: np.ndarray, hold: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One loop sample with the commanded voltages [V] (N,): the rewards, and which
        episodes terminated (a fall, or a non-finite state) and were truncated (the episode's
        length). The bicycles ``hold`` (a mask; they were reset by the last ``reset``) stay in
        their first state, their episodes not begun."""
        stepper = self.stepper
        assert stepper is not None
        if self.sample >= stepper.loop.plan.samples - 2:
            raise InputError("every episode of the batch is over: reset first", key="action")
        stepper.actuate(self.sample, volts, stepper.clip(volts))
        self.sample += 1
        self.steps += 1
        if hold is not None:
            stepper.physics.adopt(self._start, hold)
            stepper.previous[hold] = stepper.applied[hold] = 0.0
            self.steps[hold] = 0
        self._observe()
        tilt = stepper.tilt
        terminated = ~(np.abs(tilt) <= self.fall_rad)
        truncated = self.steps >= self.options.episode_samples
        if truncated.any():
            truncated &= ~terminated
        return self._reward(tilt, terminated), terminated, truncated

    def _reward(self, tilt: np.ndarray, terminated: np.ndarray) -> np.ndarray:
        """1 - (theta / fall limit)^2 - effort (U / supply)^2 - wheel (phi_dot / ref)^2 of the
        true theta, the applied U and the true phi_dot; 0 for a terminated episode's last step."""
        stepper = self.stepper
        assert stepper is not None
        effort = self.obs[:, 3] * self._effort_scale
        wheel = stepper.qvel[self._wheel_dof] * self._wheel_scale
        ratio = tilt * self._tilt_scale
        reward = 1.0 - ratio * ratio - effort * effort - wheel * wheel
        if terminated.any():
            reward[terminated] = 0.0
        return reward
