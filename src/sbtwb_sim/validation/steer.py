"""MuJoCo's Whipple bicycle linearised about steady straight running: its lean-steer eigenvalues.

The linearisation is MuJoCo's own continuous-time forward dynamics (``mj_forward``'s
accelerations, constraint solver and no-slip solver included) differentiated by central finite
differences about straight running at the speed v, the contacts settled
(:func:`~sbtwb_sim.physics.steer_pose.settle_rolling`). No time step's integration error enters
the eigenvalues; the contact model's softness does.

The coordinates: a bicycle rolling straight is symmetric under the mirror y -> -y, so the
linear dynamics split into a symmetric part (forward speed, bounce, pitch, the wheels' spin) and
an antisymmetric part, which holds the lean and steer. Of the antisymmetric part the lateral
position and the heading are cyclic (the dynamics do not depend on them) once the frame's linear
velocity is taken in the frame's own axes. What remains is the state

``s = (lean, steer, lateral velocity of the rear hub, roll rate, yaw rate, steer rate)``

(lean and steer [rad], the velocity [m/s] in the rear frame's axes, the rates [rad/s]). The
rolling contacts tie the lateral velocity and the yaw rate to the other four: of the six
eigenvalues of ``ds/dt = A s`` two belong to the tyres' lateral creep and are fast (of the order
of the contact's inverse time constant); the other four are the benchmark's lean-steer
eigenvalues. They are told apart by their magnitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..bicycle.benchmark import BenchmarkBicycle
from ..bicycle.speeds import Mode, crossing_speed
from ..physics.steer_build import SteerContact, SteerIndex, steer_spec
from ..physics.steer_pose import settle_rolling

__all__ = [
    "CAPSIZE_BRACKET_M_S",
    "MIN_SEPARATION",
    "WEAVE_BRACKET_M_S",
    "LeanSteerLinearisation",
    "capsize_speed",
    "linearise_lean_steer",
    "mujoco_eigenvalues",
    "relative_errors",
    "weave_speed",
]

WEAVE_BRACKET_M_S = (3.0, 5.5)
"""Speeds [m/s] between which the benchmark bicycle's weave pair crosses into the left half."""

CAPSIZE_BRACKET_M_S = (5.0, 7.5)
"""Speeds [m/s] between which its capsize eigenvalue crosses into the right half."""

_STEP = 1e-6  # central-difference step of each state [rad, m/s, rad/s]
MIN_SEPARATION = 5.0
"""The smallest ratio of the slowest creep eigenvalue's magnitude to the fastest lean-steer
one's that :func:`mujoco_eigenvalues` accepts (below it, magnitude cannot tell them apart)."""


@dataclass(frozen=True)
class LeanSteerLinearisation:
    """MuJoCo's antisymmetric dynamics about straight running at one speed.

    Attributes
    ----------
    speed_m_s : float
        Forward speed [m/s].
    a : ndarray, shape (6, 6)
        ``ds/dt = a s`` in the state of the module's docstring [SI].
    eigenvalues : ndarray, shape (6,)
        Of ``a``, by increasing magnitude [1/s]; the first four are the lean-steer ones.
    """

    speed_m_s: float
    a: np.ndarray
    eigenvalues: np.ndarray

    @property
    def lean_steer(self) -> np.ndarray:
        """The four lean-steer eigenvalues [1/s], sorted by real then imaginary part."""
        return _sorted(self.eigenvalues[:4])

    @property
    def separation(self) -> float:
        """The smallest fast (creep) eigenvalue's magnitude over the largest lean-steer one's."""
        return float(abs(self.eigenvalues[4]) / max(abs(self.eigenvalues[3]), 1e-300))


def _sorted(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=complex)
    return v[np.lexsort((v.imag, v.real))]


class _Rates:
    """``ds/dt`` of the reduced state at a perturbation of the settled straight running."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, index: SteerIndex) -> None:
        self.model, self.data, self.ix = model, data, index
        self.qpos0 = data.qpos.copy()
        self.qvel0 = data.qvel.copy()
        self.act0 = data.act.copy()
        self.warm0 = data.qacc_warmstart.copy()
        a = index.root_qpos
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, self.qpos0[a + 3 : a + 7])
        d = index.root_dof
        self.vb0 = rot.reshape(3, 3).T @ self.qvel0[d : d + 3]

    def __call__(self, s: np.ndarray) -> np.ndarray:
        m, dt, ix = self.model, self.data, self.ix
        a, d = ix.root_qpos, ix.root_dof
        lean, steer, vy, wx, wz, steer_rate = s
        dt.qpos[:] = self.qpos0
        dt.qvel[:] = self.qvel0
        dt.act[:] = self.act0
        dt.qacc_warmstart[:] = self.warm0
        quat = self.qpos0[a + 3 : a + 7].copy()
        mujoco.mju_quatIntegrate(quat, np.array([lean, 0.0, 0.0]), 1.0)
        dt.qpos[a + 3 : a + 7] = quat
        dt.qpos[ix.steer_qpos] += steer
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, quat)
        rot = rot.reshape(3, 3)
        vb = self.vb0 + np.array([0.0, vy, 0.0])
        dt.qvel[d : d + 3] = rot @ vb
        dt.qvel[d + 3] += wx
        dt.qvel[d + 5] += wz
        dt.qvel[ix.steer_dof] += steer_rate
        mujoco.mj_forward(m, dt)
        omega = dt.qvel[d + 3 : d + 6]
        vb_dot = rot.T @ dt.qacc[d : d + 3] - np.cross(omega, vb)
        return np.array(
            [
                omega[0],
                dt.qvel[ix.steer_dof],
                vb_dot[1],
                dt.qacc[d + 3],
                dt.qacc[d + 5],
                dt.qacc[ix.steer_dof],
            ]
        )


def linearise_lean_steer(
    bicycle: BenchmarkBicycle,
    speed_m_s: float,
    contact: SteerContact | None = None,
) -> LeanSteerLinearisation:
    """MuJoCo's lean-steer dynamics about straight running at ``speed_m_s`` [m/s].

    Parameters
    ----------
    bicycle : BenchmarkBicycle
        The benchmark's parameters (e.g. a ``BenchmarkBicycle``).
    speed_m_s : float
        Forward speed [m/s]; the bicycle coasts (no drive torque).
    contact : SteerContact, optional
        The contact and solver settings (defaults: :class:`SteerContact`).
    """
    model = steer_spec(bicycle, contact).compile()
    data = mujoco.MjData(model)
    index = SteerIndex(model)
    settle_rolling(model, data, index, bicycle, speed_m_s)
    rates = _Rates(model, data, index)
    a = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = _STEP
        a[:, j] = (rates(e) - rates(-e)) / (2 * _STEP)
    values = np.linalg.eigvals(a)
    return LeanSteerLinearisation(float(speed_m_s), a, values[np.argsort(np.abs(values))])


def mujoco_eigenvalues(
    bicycle: BenchmarkBicycle, speed_m_s: float, contact: SteerContact | None = None
) -> np.ndarray:
    """The four lean-steer eigenvalues [1/s] of MuJoCo's bicycle at ``speed_m_s`` [m/s].

    Continuous time, sorted by real then imaginary part (:func:`linearise_lean_steer`).

    Raises
    ------
    ValueError
        If the tyres' creep eigenvalues are not at least :data:`MIN_SEPARATION` times faster
        than the lean-steer ones (a contact too soft for this bicycle and speed: lower
        ``SteerContact.timeconst_s`` and ``timestep_s``).
    """
    lin = linearise_lean_steer(bicycle, speed_m_s, contact)
    if not lin.separation >= MIN_SEPARATION:
        raise ValueError(
            f"at {speed_m_s} m/s the tyres' creep eigenvalues {lin.eigenvalues[4:]} are not "
            f"{MIN_SEPARATION:g} times faster than the lean-steer ones: the contact is too soft"
        )
    return lin.lean_steer


def relative_errors(mujoco_values: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``|delta lambda| / max(|lambda|, 1 1/s)`` of each reference eigenvalue against its nearest
    partner in ``mujoco_values`` (matched one to one, the best total first) [-]."""
    from itertools import permutations

    ref = np.asarray(reference, dtype=complex)
    got = np.asarray(mujoco_values, dtype=complex)
    best = min(permutations(range(len(got))), key=lambda pm: np.abs(got[list(pm)] - ref).sum())
    return np.abs(got[list(best)] - ref) / np.maximum(np.abs(ref), 1.0)


def weave_speed(
    bicycle: BenchmarkBicycle,
    contact: SteerContact | None = None,
    bracket: tuple[float, float] = WEAVE_BRACKET_M_S,
) -> float:
    """MuJoCo's weave speed [m/s]: where the weave pair's real part crosses zero in ``bracket``."""
    return _crossing(bicycle, contact, "weave", bracket)


def capsize_speed(
    bicycle: BenchmarkBicycle,
    contact: SteerContact | None = None,
    bracket: tuple[float, float] = CAPSIZE_BRACKET_M_S,
) -> float:
    """MuJoCo's capsize speed [m/s]: where the capsize eigenvalue crosses zero in ``bracket``."""
    return _crossing(bicycle, contact, "capsize", bracket)


def _crossing(
    bicycle: BenchmarkBicycle,
    contact: SteerContact | None,
    mode: Mode,
    bracket: tuple[float, float],
) -> float:
    """The benchmark's bracketed root finder (:func:`~sbtwb_sim.bicycle.speeds.crossing_speed`)
    on MuJoCo's eigenvalues [m/s]; ValueError when ``bracket`` holds no crossing."""
    speed = crossing_speed(
        lambda v: mujoco_eigenvalues(bicycle, v, contact), mode, bracket, xtol=1e-6
    )
    if speed is None:
        raise ValueError(f"no {mode} crossing between {bracket[0]} and {bracket[1]} m/s")
    return speed
