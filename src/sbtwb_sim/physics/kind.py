"""What the loop needs of a MuJoCo model kind, and the names of the kinds.

A model kind builds N independent bicycles in one ``MjModel`` (no contact between them), gives
the index of the addresses the loop reads and writes every sample, puts the bicycles at their
initial state, reads their tilt, applies a lateral force and a load, and parks the bicycles whose
run has ended. :mod:`~sbtwb_sim.physics.hinge` and :mod:`~sbtwb_sim.physics.wheels` implement it;
:func:`sbtwb_sim.physics.registry.model_kind` gives the kind of a name.

This module does not load MuJoCo (its names serve the configuration).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    import mujoco

    from ..plant import BikeParameters

from ..settings import MODEL_KIND_NAMES

__all__ = ["MODEL_KIND_NAMES", "ModelKind", "TiltReader", "strided"]

TiltReader = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``(qpos, qvel) -> (theta [rad], theta_dot [rad/s])``, one entry per bicycle."""


@runtime_checkable
class ModelKind(Protocol):
    """A model kind: how to build N bicycles in one MjModel and read and drive their state.

    An index (one per bicycle, e.g. :class:`~sbtwb_sim.physics.hinge.ModelIndex`) holds the
    bicycle's name ``prefix`` and the ids and addresses the loop uses: ``motor`` (actuator),
    ``frame``, ``flywheel``, ``payload`` (bodies; ``payload`` None in the simulation's models),
    ``imu_site``, ``wheel_qpos``, ``wheel_dof``, and the ``sensordata`` addresses ``accel``,
    ``gyro``, ``wheel_angle``, ``wheel_speed``, ``motor_force``.
    """

    name: str
    """The kind's ``[simulation] model`` name (one of :data:`MODEL_KIND_NAMES`)."""

    def single(self, params: BikeParameters, supply_v: float | None) -> mujoco.MjModel:
        """One bicycle as the picture shows it; ``supply_v`` [V] bounds the motor (None: not)."""
        ...

    def picture(self, params: BikeParameters, config: Any) -> mujoco.MjModel:
        """The one-bicycle model a recording draws for a run of ``config`` (a SimConfig)."""
        ...

    def build(
        self,
        params: list[BikeParameters],
        supplies: list[float | None],
        configs: Any = None,
    ) -> tuple[mujoco.MjModel, list[Any]]:
        """``len(params)`` bicycles in one model (names prefixed ``b0/``, ``b1/``, ...), each
        bounded by its supply [V], and the index of each; ``configs`` their SimConfigs."""
        ...

    def state_addresses(self, indices: list[Any]) -> tuple[np.ndarray, ...]:
        """``(tilt qpos, tilt dof, flywheel qpos, flywheel dof)``: one int array each."""
        ...

    def start(
        self, model: mujoco.MjModel, data: mujoco.MjData, indices: list[Any], configs: list
    ) -> None:
        """Every bicycle at rest, tilted by its ``theta0_deg`` (``data`` fresh)."""
        ...

    def reader(self, indices: list[Any]) -> TiltReader:
        """The loop's read-out of theta and theta_dot at every sample (what the run records)."""
        ...

    def park(
        self, model: mujoco.MjModel, data: mujoco.MjData, indices: list[Any], rows: Any
    ) -> None:
        """The bicycles of ``rows`` (their run has ended) put at rest upright."""
        ...

    def apply_force(
        self,
        xfrc_applied: np.ndarray,
        frames: Any,
        force_n: np.ndarray,
        moment_nm: np.ndarray,
        com_height_m: np.ndarray,
        theta_rad: np.ndarray,
    ) -> None:
        """A lateral force on each frame at the height of its centre of mass, less a moment."""
        ...

    def apply_load(
        self,
        model: mujoco.MjModel,
        frame: int,
        base: tuple[float, np.ndarray, np.ndarray, np.ndarray],
        load: tuple[float, Sequence[float], Sequence[float]],
    ) -> None:
        """The frame body's inertial set to its own ``base`` and the ``load`` as one body."""
        ...


def strided(addresses: np.ndarray) -> slice | np.ndarray:
    """The same selection as the integer array ``addresses``, as a slice where it is one.

    The batched loop reads and writes one address per bicycle every sample; N bicycles of one
    model usually sit at a constant stride, and a slice is a view that numpy walks several times
    faster than a gather through an index array. Reading through a slice gives a view: copy it
    where the source changes while the values are still needed.
    """
    a = np.asarray(addresses, dtype=np.intp).ravel()
    if a.size == 0:
        return a
    if a.size == 1:
        return slice(int(a[0]), int(a[0]) + 1)
    step = int(a[1] - a[0])
    if step > 0 and np.array_equal(a, a[0] + step * np.arange(a.size)):
        return slice(int(a[0]), int(a[-1]) + 1, step)
    return a
