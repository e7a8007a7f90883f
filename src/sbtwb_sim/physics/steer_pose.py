"""The Whipple bicycle's lean and steer read out of its joints, and the bicycle put rolling.

Lean (the paper's phi, > 0 to the right) is the rear frame's roll about its own forward axis,
read from the free joint's quaternion; steer (delta, > 0 to the right) is the ``steer`` hinge.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..bicycle.benchmark import BenchmarkBicycle
from .steer_build import SteerIndex

__all__ = ["drive_at", "lean_steer", "place_rolling", "settle_rolling"]


def lean_steer(data: mujoco.MjData, index: SteerIndex) -> tuple[float, float, float, float]:
    """(lean [rad], steer [rad], lean rate [rad/s], steer rate [rad/s]) of the bicycle now.

    The lean is ``atan2(R[2,1], R[2,2])`` of the rear frame's rotation ``R = Rz Ry Rx`` (yaw,
    pitch, roll) and its rate ``p + (q sin(lean) + r cos(lean)) tan(pitch)`` from the body
    angular velocity (p, q, r); MuJoCo's +x roll leans the bicycle to the right (y is left).
    """
    w, x, y, z = (float(v) for v in data.qpos[index.root_qpos + 3 : index.root_qpos + 7])
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    lean = math.atan2(r21, r22)
    pitch = -math.asin(max(-1.0, min(1.0, r20)))
    p, q, r = (float(v) for v in data.qvel[index.root_dof + 3 : index.root_dof + 6])
    lean_rate = p + (q * math.sin(lean) + r * math.cos(lean)) * math.tan(pitch)
    return lean, float(data.qpos[index.steer_qpos]), lean_rate, float(data.qvel[index.steer_dof])


def place_rolling(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: SteerIndex,
    p: BenchmarkBicycle,
    speed_m_s: float,
    *,
    lean_rad: float = 0.0,
    sink_m: float = 0.0,
    pitch_rad: float = 0.0,
) -> None:
    """Put the bicycle straight along +x at the origin, leaning by ``lean_rad``, rolling at
    ``speed_m_s``, the wheels spinning without slip, steer and its rate zero.

    The frame is turned about the floor's x axis (both knife-edge contacts stay on the floor),
    lowered by ``sink_m`` (the rest penetration) and pitched by ``pitch_rad`` about the rear
    contact (the settled pitch). Only this bicycle's entries are set; call ``mj_forward``.
    """
    a, d = index.root_qpos, index.root_dof
    quat = np.empty(4)
    mujoco.mju_euler2Quat(quat, np.array([lean_rad, pitch_rad, 0.0]), "XYZ")
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    hub = rot.reshape(3, 3) @ np.array([0.0, 0.0, p.rR])
    data.qpos[a : a + 3] = hub - np.array([0.0, 0.0, sink_m])
    data.qpos[a + 3 : a + 7] = quat
    data.qpos[index.steer_qpos] = 0.0
    data.qvel[d : d + 6] = (speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0)
    data.qvel[index.rear_dof] = speed_m_s / p.rR
    data.qvel[index.front_dof] = speed_m_s / p.rF
    data.qvel[index.steer_dof] = 0.0


def settle_rolling(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: SteerIndex,
    p: BenchmarkBicycle,
    speed_m_s: float,
    duration_s: float = 0.1,
) -> None:
    """Straight running at ``speed_m_s`` with the contacts settled: upright, the bicycle rolls
    for ``duration_s`` (its vertical and pitch transients die out; by symmetry it stays upright
    and straight), then its velocities are scaled back to ``speed_m_s`` exactly."""
    mujoco.mj_resetData(model, data)
    place_rolling(model, data, index, p, speed_m_s)
    mujoco.mj_forward(model, data)
    for _ in range(round(duration_s / model.opt.timestep)):
        mujoco.mj_step(model, data)
    d = index.root_dof
    vx = float(data.qvel[d])
    if speed_m_s != 0.0 and vx != 0.0:
        scale = speed_m_s / vx
        for dof in (d, d + 1, d + 2, index.rear_dof, index.front_dof):
            data.qvel[dof] *= scale
    data.qpos[index.root_qpos : index.root_qpos + 2] = 0.0
    mujoco.mj_forward(model, data)


def drive_at(
    model: mujoco.MjModel,
    index: SteerIndex,
    data: mujoco.MjData,
    p: BenchmarkBicycle,
    speed_m_s: float,
    gain_n_m_s: float,
) -> None:
    """Command the rear wheel's speed servo to roll at ``speed_m_s`` [m/s] (target spin
    ``speed / rR``) with the gain ``gain_n_m_s`` [N m per rad/s]; gain 0 frees the wheel."""
    model.actuator_gainprm[index.drive, 0] = gain_n_m_s
    model.actuator_biasprm[index.drive, 2] = -gain_n_m_s
    data.ctrl[index.drive] = speed_m_s / p.rR
