"""The Whipple bicycle in MuJoCo, built through MjSpec: rear frame, steering head, two wheels.

The parameters are those of Meijaard et al. 2007 (the benchmark's symbols: ``w, c, lam, g, rR,
mR, IRxx, IRyy, xB, zB, mB, IBxx, IByy, IBzz, IBxz, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF,
IFxx, IFyy``) of a :class:`~sbtwb_sim.bicycle.benchmark.BenchmarkBicycle`.

Axes: MuJoCo's world has x forward, y to the left, z up; the paper's has x forward, y to the
right, z down. The two differ by a half turn about x, so a point ``(x, y, z)`` of the paper is
``(x, -y, -z)`` here, and an inertia tensor keeps its diagonal and its xz product changes sign
(``Ixz_mujoco = -Ixz_paper``). The paper's lean (about x) and steer (about the steering axis
pointing down) keep their sign: the steering hinge's axis is ``(sin lam, 0, -cos lam)``.

Bodies (upright, straight, the rear contact point at the world origin):

- ``rear_frame``: the rear frame with the rider (the paper's B), a free body (``root``), its
  origin at the rear wheel's centre, its inertial the paper's ``mB`` at ``(xB, 0, -zB)`` with
  ``IB``;
- ``rear_wheel``: on the hinge ``rear_wheel`` about y at the frame's origin, ``mR`` with
  ``(IRxx, IRyy, IRxx)``;
- ``front_frame``: the handlebar and fork (the paper's H) on the hinge ``steer``, the steering
  axis, which meets the floor at ``x = w + c``; ``mH`` at ``(xH, 0, -zH)`` with ``IH``;
- ``front_wheel``: on the hinge ``front_wheel`` about y at ``(w, 0, rF)``, ``mF`` with
  ``(IFxx, IFyy, IFxx)``.

Knife-edge rolling: each wheel's collision geom is a thin spheroid (MuJoCo ellipsoid with
semi-axes ``(r, b, r)``, ``b`` = :attr:`SteerContact.tyre_half_width_m`), a body of revolution
about the axle whose tread has the crown radius ``b^2 / r`` (a few tens of micrometres: a knife
edge for the dynamics). MuJoCo collides an ellipsoid with a plane analytically, so the contact
point and depth are smooth functions of the pose. The contact (:class:`SteerContact`): an
elliptic friction cone with ``condim = 3`` (sliding friction in both tangent directions, no
torsional or rolling friction, as the knife edge has none), a friction coefficient far above what
the runs need (the wheel never slides), a large ``impratio`` (the friction much stiffer than the
normal contact) and MuJoCo's no-slip solver, which removes the soft constraint's creep from the
friction forces. Several bicycles in one model never touch each other (collision bits).

The rear wheel has the velocity servo ``rear_drive`` [rad/s] (gain 0, a free wheel, unless a run
asks for a drive); the benchmark's bicycle coasts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from ..bicycle.benchmark import BenchmarkBicycle

__all__ = [
    "STEER_BODY_NAMES",
    "SteerContact",
    "SteerIndex",
    "add_steer_bicycle",
    "steer_axis",
    "steer_batch_spec",
    "steer_spec",
]

STEER_BODY_NAMES = ("rear_frame", "rear_wheel", "front_frame", "front_wheel")
"""The bicycle's bodies, in the order of the model's tree."""


@dataclass(frozen=True)
class SteerContact:
    """The numerical settings of the tyre-floor contact and the integration.

    The friction rows of an elliptic cone have no position term: a tyre's slip velocity relaxes
    at the rate ``2 / (impedance * timeconst_s)`` instead of being zero (creep), and the
    lean-steer dynamics lag by that much; MuJoCo keeps ``timeconst_s >= 2 timestep_s``, so the
    time step bounds how stiff the rolling constraint can be (``docs/steer.md`` measures it).

    Attributes
    ----------
    timestep_s : float
        Physics time step [s].
    integrator : str
        MuJoCo's integrator: ``"RK4"``, ``"implicitfast"``, ``"implicit"`` or ``"Euler"``.
    solver : str
        Constraint solver: ``"Newton"``, ``"CG"`` or ``"PGS"``.
    friction : float
        Sliding friction coefficient [-] of tyre and floor.
    impratio : float
        Ratio of the friction's to the normal contact's impedance [-].
    noslip_iterations : int
        Iterations of the no-slip solver (0: off).
    timeconst_s, dampratio : float
        The contact's ``solref`` [s, -].
    impedance : float
        The contact's ``solimp`` impedance (both ends) [-].
    tyre_half_width_m : float
        The tyre spheroid's axial semi-axis b [m].
    tolerance : float
        The constraint solver's tolerance [-].
    """

    timestep_s: float = 0.00025
    integrator: str = "RK4"
    solver: str = "Newton"
    friction: float = 2.0
    impratio: float = 100.0
    noslip_iterations: int = 20
    timeconst_s: float = 0.0005
    dampratio: float = 1.0
    impedance: float = 0.99
    tyre_half_width_m: float = 0.005
    tolerance: float = 1e-12


_INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
}
_SOLVERS = {
    "Newton": mujoco.mjtSolver.mjSOL_NEWTON,
    "CG": mujoco.mjtSolver.mjSOL_CG,
    "PGS": mujoco.mjtSolver.mjSOL_PGS,
}
_GEOM = mujoco.mjtGeom
_HINGE = mujoco.mjtJoint.mjJNT_HINGE
_GROUND_SIZE_M = (50.0, 50.0, 0.05)


def steer_axis(p: BenchmarkBicycle) -> tuple[float, float, float]:
    """The steering hinge's axis in the rear frame (the paper's steering axis pointing down)."""
    return (math.sin(p.lam), 0.0, -math.cos(p.lam))


def _document(g: float, contact: SteerContact) -> mujoco.MjSpec:
    """A spec with the options, the floor, a light and a camera."""
    spec = mujoco.MjSpec()
    spec.modelname = "sbtwb_steer"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = contact.timestep_s
    opt.integrator = _INTEGRATORS[contact.integrator]
    opt.solver = _SOLVERS[contact.solver]
    opt.gravity = (0.0, 0.0, -g)
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = contact.impratio
    opt.noslip_iterations = contact.noslip_iterations
    opt.tolerance = contact.tolerance
    opt.noslip_tolerance = contact.tolerance
    opt.iterations = 200
    opt.disableflags = int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    spec.default.geom.contype = 0
    spec.default.geom.conaffinity = 0
    spec.default.geom.group = 1
    ground = spec.worldbody.add_geom(name="ground", type=_GEOM.mjGEOM_PLANE, size=_GROUND_SIZE_M)
    ground.contype, ground.conaffinity, ground.group = 1, 2, 0
    ground.rgba = (0.6, 0.65, 0.6, 1.0)
    _set_contact(ground, contact)
    light = spec.worldbody.add_light(name="sun", pos=(0.0, -2.0, 4.0), dir=(0.0, 0.4, -1.0))
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    spec.worldbody.add_camera(name="side", pos=(0.5, -4.0, 1.0), xyaxes=(1, 0, 0, 0, 0.2, 1))
    return spec


def _set_contact(geom: mujoco.MjsGeom, contact: SteerContact) -> None:
    """Sliding friction only (``condim = 3``), ``solref``/``solimp`` of ``contact``."""
    d = contact.impedance
    geom.condim = 3
    geom.friction = (contact.friction, 0.0, 0.0)
    geom.solref = (contact.timeconst_s, contact.dampratio)
    geom.solimp = (d, d, 0.001, 0.5, 2.0)


def _inertial(
    body: mujoco.MjsBody,
    mass: float,
    centre: tuple[float, float, float],
    tensor: tuple[float, float, float, float],
) -> None:
    """``mass`` [kg] at ``centre`` [m, body axes]; ``tensor = (Ixx, Iyy, Izz, Ixz)`` [kg m^2]
    in MuJoCo's axes about the centre of mass."""
    ixx, iyy, izz, ixz = tensor
    body.explicitinertial = True
    body.mass = mass
    body.ipos = centre
    body.fullinertia = (ixx, iyy, izz, 0.0, ixz, 0.0)


def _add_wheel(
    parent: mujoco.MjsBody,
    name: str,
    pos: tuple[float, float, float],
    radius: float,
    mass_inertia: tuple[float, float, float],
    contact: SteerContact,
    prefix: str,
) -> None:
    """A wheel on its axle hinge (y): inertia ``(m, Ixx, Iyy)``, a thin spheroid tyre."""
    mass, i_diam, i_spin = mass_inertia
    wheel = parent.add_body(name=prefix + name, pos=pos)
    wheel.add_joint(name=prefix + name, type=_HINGE, axis=(0.0, 1.0, 0.0))
    _inertial(wheel, mass, (0.0, 0.0, 0.0), (i_diam, i_spin, i_diam, 0.0))
    b = contact.tyre_half_width_m
    tyre = wheel.add_geom(
        name=prefix + name + "_tyre", type=_GEOM.mjGEOM_ELLIPSOID, size=(radius, b, radius)
    )
    tyre.contype, tyre.conaffinity, tyre.group = 2, 1, 0
    tyre.rgba = (0.1, 0.1, 0.1, 1.0)
    _set_contact(tyre, contact)
    spoke = wheel.add_geom(
        name=prefix + name + "_spoke", type=_GEOM.mjGEOM_BOX, size=(0.01, b + 0.002, 0.9 * radius)
    )
    spoke.rgba = (1.0, 0.85, 0.0, 1.0)


def add_steer_bicycle(
    spec: mujoco.MjSpec, p: BenchmarkBicycle, contact: SteerContact, prefix: str = ""
) -> None:
    """One Whipple bicycle into ``spec`` (bodies, joints, the rear drive), names prefixed."""
    frame = spec.worldbody.add_body(name=prefix + "rear_frame", pos=(0.0, 0.0, p.rR))
    frame.add_freejoint(name=prefix + "root")
    _inertial(frame, p.mB, (p.xB, 0.0, -p.zB - p.rR), (p.IBxx, p.IByy, p.IBzz, -p.IBxz))
    frame.add_geom(
        name=prefix + "rear_frame_tube",
        type=_GEOM.mjGEOM_CAPSULE,
        fromto=(0.0, 0.0, 0.0, p.xB, 0.0, -p.zB - p.rR),
        size=(0.02, 0.0, 0.0),
        rgba=(0.8, 0.15, 0.1, 1.0),
    )
    _add_wheel(frame, "rear_wheel", (0.0, 0.0, 0.0), p.rR, (p.mR, p.IRxx, p.IRyy), contact, prefix)
    head = (p.w + p.c, 0.0, -p.rR)  # the steering axis on the floor, in the rear frame
    front = frame.add_body(name=prefix + "front_frame", pos=head)
    front.add_joint(name=prefix + "steer", type=_HINGE, axis=steer_axis(p))
    centre = (p.xH - head[0], 0.0, -p.zH - p.rR - head[2])
    _inertial(front, p.mH, centre, (p.IHxx, p.IHyy, p.IHzz, -p.IHxz))
    hub = (-p.c, 0.0, p.rF)
    front.add_geom(
        name=prefix + "fork",
        type=_GEOM.mjGEOM_CAPSULE,
        fromto=(*hub, *centre),
        size=(0.015, 0.0, 0.0),
        rgba=(0.7, 0.7, 0.75, 1.0),
    )
    _add_wheel(front, "front_wheel", hub, p.rF, (p.mF, p.IFxx, p.IFyy), contact, prefix)
    drive = spec.add_actuator(name=prefix + "rear_drive", target=prefix + "rear_wheel")
    drive.trntype = mujoco.mjtTrn.mjTRN_JOINT
    drive.set_to_velocity(kv=0.0)


def steer_spec(p: BenchmarkBicycle, contact: SteerContact | None = None) -> mujoco.MjSpec:
    """The spec of one Whipple bicycle on the floor (:class:`SteerContact`'s defaults)."""
    c = contact or SteerContact()
    spec = _document(p.g, c)
    add_steer_bicycle(spec, p, c)
    return spec


def steer_batch_spec(
    params: list[BenchmarkBicycle], contact: SteerContact | None = None
) -> mujoco.MjSpec:
    """``len(params)`` bicycles in one model, names prefixed ``b0/``, ``b1/``, ... (the first
    one's gravity; the tyres touch only the floor, so the bicycles never collide)."""
    c = contact or SteerContact()
    spec = _document(params[0].g, c)
    for i, p in enumerate(params):
        add_steer_bicycle(spec, p, c, prefix=f"b{i}/")
    return spec


class SteerIndex:
    """Addresses into ``MjData`` of one Whipple bicycle, looked up once by name.

    Attributes
    ----------
    root_qpos, root_dof : int
        ``qpos`` (position, quaternion wxyz) and ``qvel`` (world linear velocity, then the
        angular velocity in the rear frame's axes) addresses of the free joint.
    rear_dof, steer_dof, front_dof : int
        ``qvel`` addresses of the rear wheel, steering and front wheel hinges.
    steer_qpos : int
        ``qpos`` address of the steering hinge.
    rear_frame, rear_wheel, front_frame, front_wheel : int
        Body ids.
    drive : int
        Actuator id of the rear wheel's speed servo.
    rear_tyre, front_tyre : int
        Geom ids.
    """

    def __init__(self, model: mujoco.MjModel, prefix: str = "") -> None:
        x = prefix
        root = model.joint(x + "root")
        self.root_qpos = int(root.qposadr[0])
        self.root_dof = int(root.dofadr[0])
        self.rear_dof = int(model.joint(x + "rear_wheel").dofadr[0])
        self.front_dof = int(model.joint(x + "front_wheel").dofadr[0])
        self.steer_dof = int(model.joint(x + "steer").dofadr[0])
        self.steer_qpos = int(model.joint(x + "steer").qposadr[0])
        self.rear_frame = int(model.body(x + "rear_frame").id)
        self.rear_wheel = int(model.body(x + "rear_wheel").id)
        self.front_frame = int(model.body(x + "front_frame").id)
        self.front_wheel = int(model.body(x + "front_wheel").id)
        self.drive = int(model.actuator(x + "rear_drive").id)
        self.rear_tyre = int(model.geom(x + "rear_wheel_tyre").id)
        self.front_tyre = int(model.geom(x + "front_wheel_tyre").id)
