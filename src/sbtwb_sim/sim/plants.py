"""The MuJoCo model kinds the loop runs (``[simulation] model``): one object per kind.

A plant builds its compiled model for a run, puts it in the initial state, reads the true tilt
during the run and the roll states from the records afterwards. The loop
(:mod:`sbtwb_sim.sim.loop`) only talks to this interface, so the hinge model and the bicycle on its
wheels run through the same loop:

- ``model``, ``index``: the compiled model and its addresses (the names the loop uses: ``motor``,
  ``frame``, ``payload``, ``imu_site``, ``gyro``, ``accel``, ``wheel_qpos``, ``wheel_dof``);
- ``frame_com_height_m``: where ``xfrc_applied`` acts (the frame body's centre of mass);
- ``start(data, theta0_rad)``: reset ``data`` to the initial state (at rest, tilted by theta0);
- ``tilt(data)`` -> (theta, theta_dot) now, as Python floats;
- ``states(qpos, qvel)`` -> (theta, theta_dot, phi_dot) arrays from recorded rows.

``"hinge"``: :class:`HingePlant` (``models/sbtwb.xml``); ``"wheels"``:
:class:`~sbtwb_sim.sim.wheels.WheelsPlant` (``models/sbtwb_wheels.xml``).
"""

from __future__ import annotations

from typing import Any, Protocol

import mujoco
import numpy as np

from ..plant import BikeParameters
from .config import SimConfig
from .model import ModelIndex, load_model

__all__ = ["HingePlant", "Plant", "make_plant"]


class Plant(Protocol):
    """What the loop needs from a model kind (see the module's docstring)."""

    kind: str
    model: mujoco.MjModel
    index: Any
    frame_com_height_m: float

    def start(self, data: mujoco.MjData, theta0_rad: float) -> None: ...

    def tilt(self, data: mujoco.MjData) -> tuple[float, float]: ...

    def states(
        self, qpos: np.ndarray, qvel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class HingePlant:
    """The bicycle hinged to the world on its contact line (``models/sbtwb.xml``)."""

    kind = "hinge"

    def __init__(self, params: BikeParameters, config: SimConfig) -> None:
        self.model = load_model(params, supply_v=config.supply_v)
        self.index = ModelIndex(self.model)
        self.frame_com_height_m = float(params.h1)
        self._t, self._td = self.index.tilt_qpos, self.index.tilt_dof

    def start(self, data: mujoco.MjData, theta0_rad: float) -> None:
        """At rest, the tilt hinge at theta0."""
        mujoco.mj_resetData(self.model, data)
        data.qpos[self._t] = theta0_rad
        mujoco.mj_forward(self.model, data)

    def tilt(self, data: mujoco.MjData) -> tuple[float, float]:
        """(theta [rad], theta_dot [rad/s]): the tilt hinge."""
        return data.qpos.item(self._t), data.qvel.item(self._td)

    def states(
        self, qpos: np.ndarray, qvel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """theta, theta_dot, phi_dot from recorded ``qpos``/``qvel`` rows."""
        i = self.index
        return (
            qpos[..., i.tilt_qpos].copy(),
            qvel[..., i.tilt_dof].copy(),
            qvel[..., i.wheel_dof].copy(),
        )


def make_plant(config: SimConfig, params: BikeParameters) -> Plant:
    """The plant of ``config.model`` for a run (its timestep and IMU height set from ``config``)."""
    if config.model == "wheels":
        from .wheels import WheelsPlant

        plant: Plant = WheelsPlant(params, config)
    else:
        plant = HingePlant(params, config)
    plant.model.opt.timestep = config.physics_dt_s
    plant.model.site_pos[plant.index.imu_site] = (0.0, 0.0, float(config.sensor.imu_height_m))
    return plant
