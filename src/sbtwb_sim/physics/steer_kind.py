"""The model kind ``"steer"``: the paper's flywheel bicycle on two wheels with a steerable front.

The model is :mod:`~sbtwb_sim.physics.steer_flywheel`'s: the wheels model with the front wheel
on a fork on the steering axis and a steering servo. Everything the loop reads and drives (the
tilt from the free joint, the flywheel motor, the IMU, pushes and loads on the frame, the rear
drive at ``wheels.forward_speed_m_s``) is the wheels kind's (:class:`~sbtwb_sim.physics.wheels.
WheelsModel`); the steering servo holds its target, 0 (straight ahead), unless a run sets it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..plant import BikeParameters
from ..sim.config import SimConfig
from ..wheel_parameters import WheelParameters
from .steer_flywheel import (
    SteerableIndex,
    SteerGeometry,
    load_steerable_model,
    steerable_batch_spec,
)
from .wheels import WheelsModel

__all__ = ["SteerModel", "steer_addresses"]


class SteerModel(WheelsModel):
    """The model kind ``"steer"`` (:class:`~sbtwb_sim.physics.kind.ModelKind`).

    As :class:`~sbtwb_sim.physics.wheels.WheelsModel` (``start``, ``reader``,
    ``state_addresses``, ``apply_force``, ``apply_load`` inherited), with the steerable model;
    ``start`` and ``park`` also put the steering straight and at rest, its servo's target 0.

    Parameters
    ----------
    geometry : SteerGeometry, optional
        Of every bicycle it builds (defaults: :class:`SteerGeometry`'s documented values).
    """

    name = "steer"

    def __init__(self, geometry: SteerGeometry | None = None) -> None:
        self.geometry = geometry or SteerGeometry()
        """The steering geometry, front frame and servo of every bicycle built."""

    def single(
        self,
        params: BikeParameters,
        supply_v: float | None,
        wheels: WheelParameters | None = None,
    ) -> mujoco.MjModel:
        """One steerable bicycle."""
        return load_steerable_model(params, wheels, self.geometry, supply_v=supply_v)

    def _batch_spec(self, params: list[BikeParameters], ws: list[WheelParameters]) -> mujoco.MjSpec:
        """The spec of N steerable bicycles, ``b0/`` to ``b{N-1}/``."""
        return steerable_batch_spec(params, ws, self.geometry)

    def _index(self, model: mujoco.MjModel, prefix: str) -> SteerableIndex:
        """The addresses of the steerable bicycle ``prefix`` in ``model``."""
        return SteerableIndex(model, prefix)

    def start(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        indices: list[SteerableIndex],
        configs: list[SimConfig],
        params: list[BikeParameters] | None = None,
    ) -> None:
        """As the wheels kind, the steering straight at rest, its target 0."""
        super().start(model, data, indices, configs, params)
        for ix in indices:
            _straighten(data, ix)
        mujoco.mj_forward(model, data)

    def park(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        indices: list[SteerableIndex],
        rows: object,
    ) -> None:
        """As the wheels kind, the steering straight at rest."""
        super().park(model, data, indices, rows)
        for i in np.flatnonzero(rows):
            _straighten(data, indices[int(i)])


def steer_addresses(indices: list[SteerableIndex]) -> tuple[np.ndarray, ...]:
    """``(steer qpos, steer dof, steering servo, rear drive)`` of every bicycle, for a loop that
    commands the steering (``ctrl[servo] = steer target [rad]``) and the forward speed
    (``ctrl[drive] = speed / wheel radius [rad/s]``) and reads the steer angle and rate."""
    return tuple(
        np.array(v, dtype=np.intp)
        for v in (
            [ix.steer_qpos for ix in indices],
            [ix.steer_dof for ix in indices],
            [ix.steer_servo for ix in indices],
            [ix.drive for ix in indices],
        )
    )


def _straighten(data: mujoco.MjData, ix: SteerableIndex) -> None:
    data.qpos[ix.steer_qpos] = 0.0
    data.qvel[ix.steer_dof] = 0.0
    data.ctrl[ix.steer_servo] = 0.0
