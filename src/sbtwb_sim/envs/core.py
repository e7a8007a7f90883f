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
        self._last_sample = 0
        self._terms = np.zeros((size, 3))  # the reward's scaled theta, U and phi_dot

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
        if self._in_place(rows):
            picked = [self.configs[i] for i in np.flatnonzero(rows)]
            stepper = self.stepper
            assert stepper is not None
            self._start = stepper.physics.restart(rows, picked)  # for step(hold=...)
            stepper.previous[rows] = stepper.applied[rows] = 0.0
        else:
            self._rebuild(rows)
        self.steps[rows] = 0
        self._observe()

    def _in_place(self, rows: np.ndarray) -> bool:
        """The bicycles ``rows`` can start again in the batch's model: nothing is randomised
        into the model (no campaign), nothing depends on the batch's sample counter, and their
        runs have not been ended by the loop."""
        stepper, options = self.stepper, self.options
        if stepper is None or options.campaign is not None or not options.vector_safe:
            return False
        return bool(stepper.running[rows].all())

    def _rebuild(self, rows: np.ndarray) -> None:
        """A new batch for the current experiments; the bicycles not in ``rows`` keep their
        state."""
        stepper = open_loop(plan_group(self.configs, self.params), INPUTS, self.record, self.record)
        old, keep = self.stepper, ~rows
        if old is not None and keep.any():
            stepper.physics.adopt(old.physics.data, keep)
            stepper.previous[keep] = old.previous[keep]
            stepper.applied[keep] = old.applied[keep]
        self.stepper, self.sample = stepper, 0
        self._last_sample = stepper.loop.plan.samples - 2  # the loop's own end stays ahead
        self._wheel_dof = stepper.physics.wheel_speeds
        self._start = copy.copy(stepper.physics.data)  # for step(hold=...)
        stepper.signals = self.obs[:, : len(INPUTS)]  # measure fills the observation in place

    def _observe(self) -> None:
        stepper = self.stepper
        assert stepper is not None
        stepper.measure(self.sample)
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
        if self.sample >= self._last_sample:  # the batch's own end: a new one, every bicycle kept
            if not self._in_place(np.zeros(self.size, dtype=bool)):
                raise InputError("every episode of the batch is over: reset first", key="action")
            self._rebuild(np.zeros(self.size, dtype=bool))
            stepper = self.stepper
            assert stepper is not None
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
        terms = self._terms
        np.multiply(tilt, self._tilt_scale, out=terms[:, 0])
        np.multiply(self.obs[:, 3], self._effort_scale, out=terms[:, 1])
        np.multiply(stepper.qvel[self._wheel_dof], self._wheel_scale, out=terms[:, 2])
        reward = 1.0 - np.einsum("ij,ij->i", terms, terms)
        if terminated.any():
            reward[terminated] = 0.0
        return reward
