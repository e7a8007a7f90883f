"""The model kind ``"wheels"``: the bicycle as a free body on two wheels, with floor contact.

The hinge model (:mod:`sbtwb_sim.physics.hinge`) hinges the frame to the world on the ground
contact line, so MuJoCo integrates exactly the paper's 3-state ODE. This kind lets the bicycle
stand on two wheels on a floor instead: :mod:`~sbtwb_sim.physics.wheels_build` builds it,
:mod:`~sbtwb_sim.physics.wheels_pose` reads its tilt and puts it upright on its tyres,
:mod:`~sbtwb_sim.physics.tyres` holds the tyres' geometry.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from ..plant import BikeParameters
from ..sim.config import SimConfig
from ..wheel_parameters import WheelParameters
from .kind import TiltReader
from .loads import FrameLoads
from .parts import set_supply
from .wheels_build import WheelsIndex, load_wheels_model, wheels_batch_spec
from .wheels_pose import place_upright, rest_sink, roll_angles, roll_states

__all__ = ["WheelsModel"]


class WheelsModel(FrameLoads):
    """The model kind ``"wheels"`` (:class:`~sbtwb_sim.physics.kind.ModelKind`).

    - ``single(params, supply_v, wheels)``: one bicycle (:func:`load_wheels_model`);
    - ``build(params, supplies, configs)``: ``len(params)`` bicycles, each with its own
      ``config.wheels``, prefixed ``b0/``, ``b1/``, ... in one model whose options and floor are
      the first one's (:func:`~sbtwb_sim.physics.wheels_build.wheels_batch_spec`); the tyres
      touch only the floor, so the bicycles never collide;
    - ``start(model, data, indices, configs)``: every bicycle at rest on its tyres at its tilt
      (:func:`place_upright`), rolling at ``wheels.forward_speed_m_s`` with the rear-wheel servo
      set when that is not 0;
    - ``reader(indices)``: theta and theta_dot from the free joints (the one read-out of the
      state, the formulas of :func:`roll_states`);
    - ``park(model, data, indices, rows)``: ended runs put back upright at rest on the floor;
    - ``state_addresses(indices)``: ``(quaternion qpos, roll dof, flywheel qpos, flywheel
      dof)``; theta itself is no qpos entry here;
    - ``apply_force``, ``apply_load``: through the frame body
      (:class:`~sbtwb_sim.physics.loads.FrameLoads`).
    """

    name = "wheels"

    def single(
        self,
        params: BikeParameters,
        supply_v: float | None,
        wheels: WheelParameters | None = None,
    ) -> mujoco.MjModel:
        """One bicycle on its wheels."""
        return load_wheels_model(params, wheels, supply_v=supply_v)

    def picture(self, params: BikeParameters, config: SimConfig) -> mujoco.MjModel:
        """The one-bicycle model a recording draws for a run of ``config``."""
        return self.single(params, config.loop.supply_v, config.wheels)

    def build(
        self,
        params: list[BikeParameters],
        supplies: list[float | None],
        configs: list[SimConfig] | None = None,
    ) -> tuple[mujoco.MjModel, list[WheelsIndex]]:
        """N bicycles in one model, and the index of each."""
        ws = [c.wheels for c in configs] if configs else [WheelParameters()] * len(params)
        model = self._batch_spec(params, ws).compile()
        for i, supply in enumerate(supplies):
            set_supply(model, supply, f"b{i}/motor")
        indices = [self._index(model, f"b{i}/") for i in range(len(params))]
        for ix, p in zip(indices, params, strict=True):
            ix.bike = p  # for the rest sink at the start
        return model, indices

    def _batch_spec(self, params: list[BikeParameters], ws: list[WheelParameters]) -> mujoco.MjSpec:
        """The spec of N bicycles, ``b0/`` to ``b{N-1}/``."""
        return wheels_batch_spec(params, ws)

    def _index(self, model: mujoco.MjModel, prefix: str) -> WheelsIndex:
        """The addresses of the bicycle ``prefix`` in ``model``."""
        return WheelsIndex(model, prefix)

    def start(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        indices: list[WheelsIndex],
        configs: list[SimConfig],
        params: list[BikeParameters] | None = None,
    ) -> None:
        """Place every bicycle (``data`` fresh); ``mj_forward`` at the end."""
        mujoco.mj_resetData(model, data)
        for i, (ix, cfg) in enumerate(zip(indices, configs, strict=True)):
            w = cfg.wheels
            p = params[i] if params else getattr(ix, "bike", BikeParameters())
            theta = math.radians(cfg.theta0_deg)
            sink = rest_sink(_same_gravity(p, model), w)
            place_upright(model, data, theta, index=ix, sink_m=sink, reset=False)
            if w.forward_speed_m_s != 0.0:
                data.qvel[ix.root_dof : ix.root_dof + 3] = (w.forward_speed_m_s, 0.0, 0.0)
                spin = w.forward_speed_m_s / w.wheel_radius_m
                data.qvel[ix.rear_dof] = spin
                data.qvel[ix.front_dof] = spin
                model.actuator_gainprm[ix.drive, 0] = w.drive_gain_n_m_s
                model.actuator_biasprm[ix.drive, 2] = -w.drive_gain_n_m_s
                data.ctrl[ix.drive] = spin
        mujoco.mj_forward(model, data)

    def reader(self, indices: list[WheelsIndex]) -> TiltReader:
        """``(qpos, qvel) -> (theta, theta_dot)`` of every bicycle (:func:`roll_states`)."""
        quat_w = np.array([ix.root_qpos + 3 for ix in indices], dtype=np.intp)
        spin_x = np.array([ix.root_dof + 3 for ix in indices], dtype=np.intp)
        quat_x, quat_y, quat_z = quat_w + 1, quat_w + 2, quat_w + 3
        spin_y, spin_z = spin_x + 1, spin_x + 2

        def read(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return roll_angles(
                qpos[quat_w], qpos[quat_x], qpos[quat_y], qpos[quat_z],
                qvel[spin_x], qvel[spin_y], qvel[spin_z],
            )  # fmt: skip

        return read

    def read_states(
        self, qpos: np.ndarray, qvel: np.ndarray, indices: list[WheelsIndex]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """theta, theta_dot, phi_dot [rad, rad/s, rad/s], one entry per bicycle."""
        rows = [roll_states(qpos, qvel, ix) for ix in indices]
        th, thd, phd = (np.stack([r[k] for r in rows], axis=-1) for k in range(3))
        return th, thd, phd

    def park(
        self, model: mujoco.MjModel, data: mujoco.MjData, indices: list[WheelsIndex], rows: object
    ) -> None:
        """These bicycles back upright at rest on the floor, their wheels still."""
        for i in np.flatnonzero(rows):
            ix = indices[int(i)]
            place_upright(model, data, 0.0, index=ix, sink_m=0.0, reset=False)
            for body in (ix.flywheel, ix.rear_wheel, ix.front_wheel):
                dof = int(model.body_dofadr[body])
                data.qvel[dof] = 0.0
            data.ctrl[ix.drive] = 0.0

    def state_addresses(self, indices: list[WheelsIndex]) -> tuple[np.ndarray, ...]:
        """``(quaternion qpos, roll dof, flywheel qpos, flywheel dof)`` per bicycle."""
        return tuple(
            np.array(v, dtype=np.intp)
            for v in (
                [ix.root_qpos + 3 for ix in indices],
                [ix.root_dof + 3 for ix in indices],
                [ix.wheel_qpos for ix in indices],
                [ix.wheel_dof for ix in indices],
            )
        )


def _same_gravity(params: BikeParameters, model: mujoco.MjModel) -> BikeParameters:
    """``params`` with the gravity the batch model has (the first bicycle's)."""
    g = float(-model.opt.gravity[2])
    return params if params.g == g else replace(params, g=g)
