"""The identification experiment's excitation (``[excitation]`` of a scenario).

Two signals, both known to the log (``docs/identify.md`` says why both are needed):

- a PRBS on the voltage: ``+-prbs_v`` [V], a seeded random sign held for ``prbs_hold_s`` [s]
  each, added to the controller's command before the supply's clip;
- a square-wave lean reference ``+-lean_deg`` [deg] of period ``lean_period_s`` [s] (positive in
  its first half period): the controller is made to hold ``theta = theta_ref`` (its ``tilt``
  input reads ``theta_hat - theta_ref``, its ``tilt_error`` ``theta_ref - theta_hat``). Holding a
  lean takes a torque the flywheel can only give by accelerating, so the flywheel spins up and
  down and the back-EMF terms of eq. (5) show. With ``lean_ramp_s`` > 0 each switch of the
  reference is a ramp instead of a step: the square wave through a rate limit of
  ``2 lean_deg / lean_ramp_s`` [deg/s], so a switch between the two sides takes ``lean_ramp_s``
  [s] and the first rise from 0 to ``+lean_deg`` half of it (0, the default, keeps the steps).
  A step of ``2 lean_deg`` is a capture-like transient that a bicycle with a small capture
  bound cannot follow; the ramp gives the same flywheel speeds without it.

Both start at ``start_s`` [s] (after the release transient). :class:`ExcitedController` is the
loop's controller with the excitation added (a
:class:`~sbtwb_sim.discrete.ControllerImplementation`), so the kernel runs it as any other
implementation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..discrete import LoopController, discretize
from ..errors import InputError
from ..schema import Key, check_fields, in_file, read_table
from ..settings import LoopSettings

__all__ = ["EXCITATION_KEYS", "Excitation", "ExcitedController", "read_excitation"]

EXCITATION_KEYS: tuple[Key, ...] = (
    Key("prbs_v", "float", 0.0, 100.0),
    Key("prbs_hold_s", "float", 0.0, 10.0, lo_open=True),
    Key("lean_deg", "float", 0.0, 10.0),
    Key("lean_period_s", "float", 0.0, 3600.0, lo_open=True),
    Key("start_s", "float", 0.0, 3600.0),
    Key("seed", "int", 0, 2**63 - 1),
    Key("lean_ramp_s", "float", 0.0, 3600.0),
)
"""The keys of ``[excitation]`` and their ranges."""


@dataclass(frozen=True)
class Excitation:
    """The excitation (module docstring); units in the names."""

    prbs_v: float = 2.0
    prbs_hold_s: float = 0.02
    lean_deg: float = 2.0
    lean_period_s: float = 10.0
    start_s: float = 1.0
    seed: int = 0
    lean_ramp_s: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, EXCITATION_KEYS, "excitation")
        if self.lean_ramp_s > self.lean_period_s / 2:
            raise InputError(
                "must be at most half of lean_period_s",
                key="excitation.lean_ramp_s",
                value=self.lean_ramp_s,
            )

    def signals(self, period_s: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """The voltage PRBS [V] and the lean reference [rad] at every loop sample."""
        t = np.arange(samples) * period_s
        on = t >= self.start_s - 1e-12
        hold = max(1, round(self.prbs_hold_s / period_s))
        rng = np.random.default_rng(self.seed)
        signs = rng.choice((-1.0, 1.0), size=samples // hold + 1)
        prbs = np.where(on, self.prbs_v * np.repeat(signs, hold)[:samples], 0.0)
        phase = np.mod(t - self.start_s, self.lean_period_s) < self.lean_period_s / 2
        lean = np.where(on, math.radians(self.lean_deg) * np.where(phase, 1.0, -1.0), 0.0)
        if self.lean_ramp_s > 0.0:
            step = 2.0 * math.radians(self.lean_deg) * period_s / self.lean_ramp_s
            lean = _rate_limited(lean, step)
        return prbs, lean


def _rate_limited(target: np.ndarray, step: float) -> np.ndarray:
    """``target`` followed from 0 with at most ``step`` of change per sample (same units)."""
    out = np.empty_like(target)
    value = 0.0
    for k, goal in enumerate(target.tolist()):
        value += min(max(goal - value, -step), step)
        out[k] = value
    return out


def read_excitation(table: Any, file: str | None) -> Excitation:
    """The ``[excitation]`` table (errors name the file and ``excitation.KEY``)."""
    values = read_table(table, EXCITATION_KEYS, file, "excitation")
    try:
        return Excitation(**values)
    except InputError as exc:
        raise in_file(exc, file) from None


class ExcitedController:
    """A controller with the excitation added (module docstring), one bicycle.

    Parameters
    ----------
    system : control.StateSpace
        The continuous controller (discretised at the loop's rate, its anti-windup).
    loop : LoopSettings
        The loop.
    excitation : Excitation
        The signals.
    samples : int
        The run's samples.
    """

    def __init__(
        self, system: control.StateSpace, loop: LoopSettings, excitation: Excitation, samples: int
    ) -> None:
        dc = discretize(system, loop.loop_rate_hz, loop.discretization)
        self.inner = LoopController(dc, loop.anti_windup)
        self.inputs = tuple(self.inner.inputs)
        self.order = int(self.inner.order)
        self.prbs, self.lean = excitation.signals(1.0 / loop.loop_rate_hz, samples + 1)
        self._sign = np.array(
            [1.0 if s == "tilt" else -1.0 if s == "tilt_error" else 0.0 for s in self.inputs]
        )
        self._k = 0

    def reset(self) -> None:
        """At rest, back to sample 0."""
        self.inner.reset()
        self._k = 0

    def step(self, y: Sequence[float], lo: float, hi: float) -> tuple[float, float]:
        """One sample: the command with the PRBS added and its clip to ``[lo, hi]`` [V]."""
        k = min(self._k, self.prbs.size - 1)
        shifted = np.asarray(y, dtype=float) - self._sign * self.lean[k]
        u, _ = self.inner.step(tuple(shifted.tolist()), lo, hi)
        u += float(self.prbs[k])
        self._k += 1
        return u, min(max(u, lo), hi)
