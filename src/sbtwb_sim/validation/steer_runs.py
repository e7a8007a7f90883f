"""The uncontrolled Whipple bicycle coasting in MuJoCo from a small lean: its lean, steer and slip.

A run settles the bicycle rolling straight and upright at the speed
(:func:`~sbtwb_sim.physics.steer_pose.settle_rolling`), turns it about the floor's forward axis
through the contact points by the initial lean (both knife-edge contacts stay where they were),
and lets it coast: no drive, no steering torque, nothing but MuJoCo's time stepping. These runs
check the linearisation's verdicts in the nonlinear model (recovery in the self-stable band, a
fall below the weave speed, a slow capsize above the capsize speed) and measure how far the
tyres slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..bicycle.benchmark import BenchmarkBicycle
from ..physics.steer_build import SteerContact, SteerIndex, steer_spec
from ..physics.steer_pose import lean_steer, settle_rolling

__all__ = ["CoastRun", "coast", "contact_slip", "tilt_about_floor"]


@dataclass(frozen=True)
class CoastRun:
    """One coasting run, sampled.

    Attributes
    ----------
    time_s, lean_rad, steer_rad, speed_m_s, slip_m_s : ndarray
        Time [s], lean and steer [rad] (> 0 to the right), forward speed of the rear hub [m/s],
        and the largest slip speed of a tyre's material point at its contact [m/s].
    fell : bool
        The lean passed the run's fall angle (the run stopped there).
    """

    time_s: np.ndarray
    lean_rad: np.ndarray
    steer_rad: np.ndarray
    speed_m_s: np.ndarray
    slip_m_s: np.ndarray
    fell: bool


def tilt_about_floor(data: mujoco.MjData, index: SteerIndex, lean_rad: float) -> None:
    """Turn the bicycle by ``lean_rad`` about the world's x axis (on the floor, through the
    contact points of the straight bicycle); velocities unchanged."""
    a = index.root_qpos
    turn = np.array([math.cos(lean_rad / 2), math.sin(lean_rad / 2), 0.0, 0.0])
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, turn)
    data.qpos[a : a + 3] = rot.reshape(3, 3) @ data.qpos[a : a + 3]
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, turn, data.qpos[a + 3 : a + 7].copy())
    data.qpos[a + 3 : a + 7] = quat


def contact_slip(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """The largest tangential speed [m/s] of a body's material point at any active contact
    (relative to the floor, which is at rest); 0 without contacts."""
    worst = 0.0
    jacp = np.empty((3, model.nv))
    for k in range(data.ncon):
        con = data.contact[k]
        body = max(int(model.geom_bodyid[con.geom1]), int(model.geom_bodyid[con.geom2]))
        mujoco.mj_jac(model, data, jacp, None, con.pos, body)
        vel = jacp @ data.qvel
        normal = con.frame[:3]
        worst = max(worst, float(np.linalg.norm(vel - normal * (normal @ vel))))
    return worst


def _sample(model: mujoco.MjModel, data: mujoco.MjData, index: SteerIndex) -> tuple[float, ...]:
    lean, steer, _, _ = lean_steer(data, index)
    d = index.root_dof
    speed = float(np.hypot(data.qvel[d], data.qvel[d + 1]))
    return data.time, lean, steer, speed, contact_slip(model, data)


def coast(
    bicycle: BenchmarkBicycle,
    speed_m_s: float,
    *,
    lean0_deg: float = 0.5,
    duration_s: float = 5.0,
    contact: SteerContact | None = None,
    sample_s: float = 0.01,
    fall_deg: float = 45.0,
) -> CoastRun:
    """Coast from ``lean0_deg`` [deg] (steer and rates zero) at ``speed_m_s`` [m/s].

    Parameters
    ----------
    bicycle : BenchmarkBicycle
        The benchmark's parameters.
    speed_m_s : float
        The initial forward speed [m/s].
    lean0_deg : float
        The initial lean [deg] (> 0 to the right).
    duration_s, sample_s : float
        Length of the run and sampling interval [s].
    contact : SteerContact, optional
        Contact and integration settings.
    fall_deg : float
        The run stops once ``|lean|`` exceeds this [deg].
    """
    model = steer_spec(bicycle, contact).compile()
    data = mujoco.MjData(model)
    index = SteerIndex(model)
    settle_rolling(model, data, index, bicycle, speed_m_s)
    tilt_about_floor(data, index, math.radians(lean0_deg))
    data.time = 0.0
    mujoco.mj_forward(model, data)
    per_sample = max(1, round(sample_s / model.opt.timestep))
    rows = [_sample(model, data, index)]
    fell = False
    while data.time < duration_s - 1e-12 and not fell:
        for _ in range(per_sample):
            mujoco.mj_step(model, data)
        rows.append(_sample(model, data, index))
        fell = abs(rows[-1][1]) > math.radians(fall_deg)
    cols = np.array(rows).T
    return CoastRun(cols[0], cols[1], cols[2], cols[3], cols[4], fell)
