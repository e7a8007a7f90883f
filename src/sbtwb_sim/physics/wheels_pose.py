"""The wheels model's tilt read out of its free joint, and the bicycle put upright on its tyres."""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from ..plant import BikeParameters
from ..wheel_parameters import WheelParameters
from .wheels_build import WheelsIndex, load_wheels_model

__all__ = ["place_upright", "rest_sink", "roll_angles", "roll_state", "roll_states"]


def roll_states(
    qpos: np.ndarray, qvel: np.ndarray, index: WheelsIndex
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta, theta_dot, phi_dot of the wheels model from (rows of) ``qpos`` and ``qvel``.

    theta is the frame's roll: with the frame's orientation ``R = Rz(psi) Ry(beta) Rx(-theta)``
    (yaw, pitch, roll; roll about -x as the hinge model's axis), ``theta = atan2(-R[2,1],
    R[2,2])``. theta_dot is its time derivative from the body angular velocity (p, q, r):
    ``-(p + (q sin(-theta) + r cos(-theta)) tan(beta))``. phi_dot is the flywheel hinge's speed.

    Parameters
    ----------
    qpos, qvel : ndarray, shape (..., nq) and (..., nv)
        One state or a log of states.
    index : WheelsIndex
        Addresses of the model.

    Returns
    -------
    theta [rad], theta_dot [rad/s], phi_dot [rad/s] : ndarray
        Shape ``qpos.shape[:-1]``.
    """
    q = np.asarray(qpos, dtype=float)[..., index.root_qpos + 3 : index.root_qpos + 7]
    v = np.asarray(qvel, dtype=float)
    om = v[..., index.root_dof + 3 : index.root_dof + 6]
    theta, theta_dot = roll_angles(
        q[..., 0], q[..., 1], q[..., 2], q[..., 3], om[..., 0], om[..., 1], om[..., 2]
    )
    return theta, theta_dot, v[..., index.wheel_dof].copy()


def roll_angles(
    w: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    r: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """theta, theta_dot [rad, rad/s] from the frame's quaternion (w, x, y, z) and its body
    angular velocity (p, q, r) [rad/s] (:func:`roll_states`), elementwise."""
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    roll = np.arctan2(r21, r22)  # about +x
    beta = -np.arcsin(np.clip(r20, -1.0, 1.0))
    roll_rate = p + (q * np.sin(roll) + r * np.cos(roll)) * np.tan(beta)
    return -roll, -roll_rate


def roll_state(data: mujoco.MjData, index: WheelsIndex) -> tuple[float, float, float]:
    """theta [rad], theta_dot [rad/s], phi_dot [rad/s] of the wheels model now (see roll_states)."""
    th, thd, phd = roll_states(data.qpos, data.qvel, index)
    return float(th), float(thd), float(phd)


def _settled_sink(model: mujoco.MjModel, index: WheelsIndex) -> float:
    """How far the upright bicycle at rest sinks into the floor [m], found by letting it settle."""
    data = mujoco.MjData(model)
    saved = model.opt.timestep
    try:
        model.opt.timestep = min(saved, 0.0005)
        for _ in range(int(0.15 / model.opt.timestep)):  # 30 contact time constants
            mujoco.mj_step(model, data)
    finally:
        model.opt.timestep = saved
    return -float(data.qpos[index.root_qpos + 2])


def place_upright(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    theta_rad: float,
    *,
    index: WheelsIndex | None = None,
    sink_m: float | None = None,
    reset: bool = True,
) -> float:
    """Put the bicycle at rest at tilt ``theta_rad`` on both tyres, the contact points at y = 0.

    The frame is rotated by theta about -x; the tyres touch the floor at their support point (the
    spheroid's lowest point) and sink into it by the rest penetration of the upright bicycle (found
    once by letting it settle), so the run starts without a bounce. Velocities are zero.

    Parameters
    ----------
    model, data : MuJoCo model and data
        ``data`` is reset and its pose set; ``mj_forward`` is run.
    theta_rad : float
        Initial tilt [rad].
    index : WheelsIndex, optional
        Addresses (looked up if not given).
    sink_m : float, optional
        The rest penetration [m]; found by settling if not given.
    reset : bool
        Reset ``data`` first (False: set only this bicycle's free joint, for a model of several
        bicycles; then call ``mj_forward`` when all are placed).

    Returns
    -------
    float
        The penetration used [m].
    """
    idx = index or WheelsIndex(model)
    sink = _settled_sink(model, idx) if sink_m is None else float(sink_m)
    if reset:
        mujoco.mj_resetData(model, data)
    c, s = math.cos(theta_rad / 2), math.sin(theta_rad / 2)
    quat = np.array([c, -s, 0.0, 0.0])  # rotation by theta about -x
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    rot = rot.reshape(3, 3)
    tyre = idx.rear_tyre
    semi = np.asarray(model.geom_size[tyre], dtype=float)
    down = rot.T @ np.array([0.0, 0.0, -1.0])
    support_local = semi**2 * down / np.linalg.norm(semi * down)  # lowest point, wheel frame
    hub_local = np.asarray(model.body_pos[idx.rear_wheel], dtype=float)  # in the frame body
    lowest = rot @ (hub_local + support_local)  # relative to the frame origin, world axes
    origin = np.array([0.0, -lowest[1], -lowest[2] - sink])
    a = idx.root_qpos
    data.qpos[a : a + 3] = origin
    data.qpos[a + 3 : a + 7] = quat
    data.qvel[idx.root_dof : idx.root_dof + 6] = 0.0
    if reset:
        mujoco.mj_forward(model, data)
    return sink


@functools.lru_cache(maxsize=64)
def rest_sink(params: BikeParameters, wheels: WheelParameters) -> float:
    """The settled rest penetration of one upright bicycle [m] (one model of its own, cached)."""
    model = load_wheels_model(params, wheels)
    return _settled_sink(model, WheelsIndex(model))
