"""A lateral force on the frame and a load carried by it: what both model kinds apply alike.

A load rigidly fixed to the frame is, for the dynamics, the same rigid body as the frame: the
simulation carries it in the frame body's inertial (:func:`frame_inertial`) instead of a body of
its own (one body less makes ``mj_step`` cheaper). A push acts on the frame at the height of its
centre of mass (``xfrc_applied``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

__all__ = ["FrameLoads", "frame_inertial", "frame_inertials"]


def frame_inertial(
    base: tuple[float, np.ndarray, np.ndarray, np.ndarray],
    payload: tuple[float, tuple[float, float, float], tuple[float, float, float]],
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """The frame body's inertial with a payload rigidly fixed to it: one rigid body.

    Parameters
    ----------
    base : tuple
        The frame's own ``(mass [kg], ipos (3,) [m], principal inertia (3,) [kg m^2], iquat (4,)
        wxyz)``, as MuJoCo stores them (``body_mass``, ``body_ipos``, ``body_inertia``,
        ``body_iquat``).
    payload : tuple
        ``(mass [kg], centre (x, y, z) in the frame body [m], inertia about that centre along
        the frame's axes (3,) [kg m^2])``; mass 0 is no payload.

    Returns
    -------
    tuple
        ``(mass, ipos, inertia, iquat)`` of the sum: the masses add, the centre of mass is the
        mass-weighted mean, the inertia tensor about it is the sum of both tensors moved there
        (parallel axes), and its principal moments and axes (``numpy.linalg.eigh``, a proper
        rotation) are MuJoCo's ``inertia``/``iquat``. A tensor that is already diagonal keeps the
        frame's axes. With no payload, ``base`` itself, bit for bit.
    """
    m0, c0, i0, q0 = base
    mp = float(payload[0])
    if mp == 0.0:
        return float(m0), np.array(c0, float), np.array(i0, float), np.array(q0, float)
    c0 = np.asarray(c0, dtype=float)
    cp = np.asarray(payload[1], dtype=float)
    R0 = np.zeros(9)
    mujoco.mju_quat2Mat(R0, np.asarray(q0, dtype=float))
    R0 = R0.reshape(3, 3)
    mass = float(m0) + mp
    com = (float(m0) * c0 + mp * cp) / mass

    def shift(m: float, d: np.ndarray) -> np.ndarray:
        return m * (float(d @ d) * np.eye(3) - np.outer(d, d))

    tensor = (
        (R0 * np.asarray(i0, dtype=float)) @ R0.T
        + shift(float(m0), c0 - com)
        + np.diag(np.asarray(payload[2], dtype=float))
        + shift(mp, cp - com)
    )
    tensor = 0.5 * (tensor + tensor.T)
    if not np.any(tensor[~np.eye(3, dtype=bool)]):
        return mass, com, np.diag(tensor).copy(), np.array([1.0, 0.0, 0.0, 0.0])
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0.0:
        axes[:, 2] = -axes[:, 2]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.ravel())
    return mass, com, moments, quat


def frame_inertials(
    model: mujoco.MjModel, frames: Sequence[int]
) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]:
    """The frame bodies' own ``(mass, ipos, inertia, iquat)``, copied (the ``base`` of
    :func:`frame_inertial`)."""
    return [
        (
            float(model.body_mass[f]),
            model.body_ipos[f].copy(),
            model.body_inertia[f].copy(),
            model.body_iquat[f].copy(),
        )
        for f in frames
    ]


class FrameLoads:
    """``apply_force`` and ``apply_load`` of a model kind whose bicycles are pushed and loaded
    through their ``frame`` body (:class:`~sbtwb_sim.physics.kind.ModelKind`)."""

    def apply_force(
        self,
        xfrc_applied: np.ndarray,
        frames: Any,
        force_n: np.ndarray,
        moment_nm: np.ndarray,
        com_height_m: np.ndarray,
        theta_rad: np.ndarray,
    ) -> None:
        """A lateral force (+y) on each frame at its centre of mass, less a moment about x.

        ``xfrc_applied`` acts at the centre of mass; the couple ``(h - h1) up x F`` moves a
        force applied at height h there, so the moment about the contact line is
        ``force_n * com_height_m - moment_nm`` turned with the tilt. Zeros release the push.

        Parameters
        ----------
        xfrc_applied : ndarray
            ``MjData.xfrc_applied``, written in place.
        frames : slice or int array
            The frame body ids.
        force_n, moment_nm, com_height_m, theta_rad : ndarray
            Per bicycle: the force [N], the moment taken off [N m], the frame's centre of mass
            height [m], the tilt [rad].
        """
        xfrc_applied[frames, 1] = force_n
        xfrc_applied[frames, 3] = (force_n * com_height_m - moment_nm) * np.cos(theta_rad)

    def apply_load(
        self,
        model: mujoco.MjModel,
        frame: int,
        base: tuple[float, np.ndarray, np.ndarray, np.ndarray],
        load: tuple[float, Sequence[float], Sequence[float]],
    ) -> None:
        """The frame body's inertial set to its own ``base`` and ``load`` as one rigid body
        (:func:`frame_inertial`; a load of mass 0 restores ``base``)."""
        (
            model.body_mass[frame],
            model.body_ipos[frame],
            model.body_inertia[frame],
            model.body_iquat[frame],
        ) = frame_inertial(base, load)  # type: ignore[arg-type]
