"""The paper's steerable flywheel bicycle as a Whipple bicycle: its self-stable speed band.

The ``steer`` kind's bicycle (:mod:`~sbtwb_sim.physics.steer_flywheel`) with its steering free
(no servo) and its flywheel locked to the frame is a Whipple bicycle: the rear body B is the
frame with the flywheel, the front frame H the fork, the wheels the wheels model's.
:func:`steerable_as_whipple` reads its mass distribution off the compiled MuJoCo model (the
bodies' masses, centres of mass and inertia tensors in the upright reference pose) and returns
the benchmark's parameters, in the paper's axes (x forward, y right, z down, origin at the rear
contact point). The benchmark's formulae (:mod:`sbtwb_sim.bicycle.benchmark`) then give its
weave and capsize speeds, between which it balances without the flywheel.

The Whipple model has knife-edge wheels; the wheels model's tyres have a crown radius
(``WheelParameters.crown_radius_m``), which the conversion leaves out. :func:`crowned_contact`
gives the Whipple bicycle in MuJoCo tyres of that crown instead, to measure what it changes.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from ..bicycle.benchmark import BenchmarkBicycle
from ..physics.steer_build import SteerContact
from ..physics.steer_flywheel import SteerableIndex, SteerGeometry, load_steerable_model
from ..physics.tyres import tyre_semi_axes
from ..plant import BikeParameters, bike_or_default
from ..wheel_parameters import WheelParameters

__all__ = ["crowned_contact", "steerable_as_whipple"]

_FLIP = np.diag([1.0, -1.0, -1.0])  # MuJoCo's world (y left, z up) to the paper's axes


def _composite(
    model: mujoco.MjModel, data: mujoco.MjData, bodies: list[int], origin: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre [m] (paper axes, from ``origin``) and inertia tensor about it [kg m^2]
    (paper axes) of ``bodies`` as one rigid body."""
    masses = np.array([model.body_mass[b] for b in bodies])
    centres = np.array([data.xipos[b] for b in bodies])
    mass = float(masses.sum())
    com = (masses[:, None] * centres).sum(axis=0) / mass
    tensor = np.zeros((3, 3))
    for b, m, c in zip(bodies, masses, centres, strict=True):
        rot = data.ximat[b].reshape(3, 3)
        own = rot @ np.diag(model.body_inertia[b]) @ rot.T
        d = c - com
        tensor += own + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return mass, _FLIP @ (com - origin), _FLIP @ tensor @ _FLIP.T


def steerable_as_whipple(
    params: BikeParameters | None = None,
    wheels: WheelParameters | None = None,
    geometry: SteerGeometry | None = None,
) -> BenchmarkBicycle:
    """The steerable bicycle (steering free, flywheel locked) in the benchmark's parameters.

    Parameters
    ----------
    params, wheels, geometry : optional
        The bicycle (defaults: Table I, the documented wheels, :class:`SteerGeometry`).
    """
    p, w = bike_or_default(params), wheels or WheelParameters()
    s = geometry or SteerGeometry()
    model = load_steerable_model(p, w, s)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ix = SteerableIndex(model)
    rear_contact = np.array([-w.wheelbase_m / 2, 0.0, 0.0])
    m_b, c_b, i_b = _composite(model, data, [ix.frame, ix.flywheel], rear_contact)
    m_h, c_h, i_h = _composite(model, data, [ix.fork], rear_contact)
    i_spin, i_diam = w.wheel_spin_inertia_kg_m2, w.wheel_diametral_inertia_kg_m2
    r = w.wheel_radius_m
    return BenchmarkBicycle(
        w=w.wheelbase_m, c=s.trail_m, lam=s.axis_tilt_rad, g=p.g,
        rR=r, mR=w.wheel_mass_kg, IRxx=i_diam, IRyy=i_spin,
        xB=float(c_b[0]), zB=float(c_b[2]), mB=m_b,
        IBxx=float(i_b[0, 0]), IByy=float(i_b[1, 1]), IBzz=float(i_b[2, 2]), IBxz=float(i_b[0, 2]),
        xH=float(c_h[0]), zH=float(c_h[2]), mH=m_h,
        IHxx=float(i_h[0, 0]), IHyy=float(i_h[1, 1]), IHzz=float(i_h[2, 2]), IHxz=float(i_h[0, 2]),
        rF=r, mF=w.wheel_mass_kg, IFxx=i_diam, IFyy=i_spin,
    )  # fmt: skip


def crowned_contact(
    wheels: WheelParameters | None = None, base: SteerContact | None = None
) -> SteerContact:
    """The Whipple model's contact settings with tyres of the wheels model's crown radius (the
    spheroid's axial semi-axis ``sqrt(crown r)``, :func:`~sbtwb_sim.physics.tyres.
    tyre_semi_axes`)."""
    _, b = tyre_semi_axes(wheels or WheelParameters())
    return replace(base or SteerContact(), tyre_half_width_m=float(b))
