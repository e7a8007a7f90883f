"""The paper's flywheel bicycle with a steerable front wheel: the ``steer`` model kind's model.

It is the wheels model (:mod:`~sbtwb_sim.physics.wheels_build`: a free frame on two spheroid
tyres, the flywheel, its DC motor, the IMU, the rear drive, the same names and sensors) with the
front wheel no longer fixed in the frame: it turns with a ``fork`` body (fork and handlebar) on
the hinge ``steer``, the steering axis, tilted back by :attr:`SteerGeometry.axis_tilt_rad` from
the vertical, meeting the floor :attr:`SteerGeometry.trail_m` ahead of the front contact point.
At steer 0 every body sits where the wheels model has it. The fork's mass is taken out of the
frame body (its centre of mass and roll inertia corrected), so the bicycle as a whole keeps Table
I's ``m1``, ``h1`` and ``I1``.

The steering actuator ``steer_servo`` is a position servo (``kp``, ``kv``) with a torque limit,
as on autonomous bicycles; its target is 0 (straight ahead) unless a run sets ``ctrl``. Sign:
steer > 0 turns the front wheel to the left (+y), about the steering axis pointing up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from ..errors import InputError
from ..plant import BikeParameters, bike_or_default
from ..wheel_parameters import WheelParameters
from .parts import add_sensor, set_supply
from .tyres import tyre_semi_axes
from .wheels_build import WheelsIndex, _wheels_document, add_wheels_bicycle

__all__ = [
    "SteerGeometry",
    "SteerableIndex",
    "add_steerable_bicycle",
    "load_steerable_model",
    "steerable_batch_spec",
    "steerable_spec",
]


@dataclass(frozen=True)
class SteerGeometry:
    """The steering geometry, front frame and steering servo of the paper's bicycle.

    The paper (Trung et al. 2025) gives no steering geometry; these are assumptions, each from
    the source named.

    Attributes
    ----------
    axis_tilt_rad : float
        Steering axis tilt from the vertical [rad]. pi/10 (18 deg, a 72 deg head angle): the
        benchmark bicycle's (Meijaard et al. 2007, Table 1), typical of city bicycles.
    trail_m : float
        Trail [m]. 0.046 m: the benchmark's 0.08 m scaled by the wheel radii (0.2 / 0.35).
    fork_mass_kg : float
        Mass of the fork with the handlebar [kg], part of Table I's m1. 0.3 kg: assumption, a
        small steel fork and bar.
    fork_inertia_kg_m2 : float
        Its principal moments about its centre of mass, all three [kg m^2]. 0.002: assumption
        (0.3 kg within about 0.1 m of its centre).
    servo_kp_n_m_rad, servo_kv_n_m_s_rad : float
        The steering servo's stiffness [N m/rad] and damping [N m s/rad]. 20 and 0.5:
        assumption, a servo that holds the steer within a fraction of a degree against the
        front frame's own torques.
    servo_torque_limit_n_m : float
        The servo's torque limit [N m]. 2.0: a large hobby servo (about 20 kg cm).
    """

    axis_tilt_rad: float = math.pi / 10
    trail_m: float = 0.08 * 0.2 / 0.35
    fork_mass_kg: float = 0.3
    fork_inertia_kg_m2: float = 0.002
    servo_kp_n_m_rad: float = 20.0
    servo_kv_n_m_s_rad: float = 0.5
    servo_torque_limit_n_m: float = 2.0


def _fork_centre(w: WheelParameters, s: SteerGeometry) -> tuple[float, float, float]:
    """The fork's centre of mass in the fork body (origin on the floor on the steering axis):
    halfway up the axis between the floor and the top of the wheel [m]."""
    up = 1.5 * w.wheel_radius_m
    return (-up * math.tan(s.axis_tilt_rad), 0.0, up)


def _take_fork_out_of_frame(
    frame: mujoco.MjsBody, fork_at: tuple[float, float, float], s: SteerGeometry
) -> None:
    """The frame body's inertial less the fork's mass at ``fork_at`` (frame axes): its centre of
    mass moved, its roll moment corrected by the parallel-axis theorem."""
    m0, (x0, y0, z0) = float(frame.mass), tuple(float(v) for v in frame.ipos)
    mf = s.fork_mass_kg
    m = m0 - mf
    x, z = (m0 * x0 - mf * fork_at[0]) / m, (m0 * z0 - mf * fork_at[2]) / m
    roll0 = float(frame.inertia[0])
    # roll inertia about the whole bicycle's axis is kept: I0 + m0 (z0-h)^2 = I + m (z-h)^2 + fork
    roll = roll0 + m0 * z0**2 - m * z**2 - mf * fork_at[2] ** 2 - s.fork_inertia_kg_m2
    # (the common height h cancels because m0 z0 = m z + mf z_fork)
    if m <= 0.0 or roll <= 0.0:
        raise InputError(
            "the fork takes more mass or roll inertia than the frame holds",
            key="fork_mass_kg",
            value=mf,
        )
    frame.mass = m
    frame.ipos = (x, y0, z)
    frame.inertia = (roll, float(frame.inertia[1]), float(frame.inertia[2]))


def add_steerable_bicycle(
    spec: mujoco.MjSpec,
    p: BikeParameters,
    w: WheelParameters,
    s: SteerGeometry,
    *,
    prefix: str = "",
    payload: bool = True,
) -> None:
    """One steerable bicycle into ``spec`` (the wheels model's, the front wheel on a fork)."""
    add_wheels_bicycle(spec, p, w, prefix=prefix, payload=payload)
    spec.delete(spec.body(prefix + "front_wheel"))
    frame = spec.body(prefix + "frame")
    r, b = tyre_semi_axes(w)
    hub_x = w.wheelbase_m / 2
    head = (hub_x + s.trail_m, 0.0, 0.0)  # the steering axis on the floor, frame axes
    fork = frame.add_body(name=prefix + "fork", pos=head)
    lam = s.axis_tilt_rad
    fork.add_joint(
        name=prefix + "steer",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=(-math.sin(lam), 0, math.cos(lam)),
    )
    centre = _fork_centre(w, s)
    fork.explicitinertial = True
    fork.mass = s.fork_mass_kg
    fork.ipos = centre
    fork.inertia = (s.fork_inertia_kg_m2,) * 3
    _take_fork_out_of_frame(frame, tuple(c + h for c, h in zip(centre, head, strict=True)), s)
    fork.add_geom(
        name=prefix + "fork_leg",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=(-s.trail_m, 0.0, r, *centre),
        size=(0.012, 0.0, 0.0),
        material=prefix + "metal",
    )
    _add_front_wheel(spec, fork, w, (-s.trail_m, 0.0, r), (r, b), prefix)
    # deleting the wheel took its sensor (the last of the wheels model's) with it
    add_sensor(
        spec,
        prefix + "front_wheel_speed",
        mujoco.mjtSensor.mjSENS_JOINTVEL,
        mujoco.mjtObj.mjOBJ_JOINT,
        prefix + "front_wheel",
    )
    servo = spec.add_actuator(name=prefix + "steer_servo", target=prefix + "steer")
    servo.trntype = mujoco.mjtTrn.mjTRN_JOINT
    servo.set_to_position(kp=s.servo_kp_n_m_rad, kv=s.servo_kv_n_m_s_rad)
    servo.forcelimited = True
    servo.forcerange = (-s.servo_torque_limit_n_m, s.servo_torque_limit_n_m)


def _add_front_wheel(
    spec: mujoco.MjSpec,
    fork: mujoco.MjsBody,
    w: WheelParameters,
    hub: tuple[float, float, float],
    semi: tuple[float, float],
    prefix: str,
) -> None:
    """The front wheel on its axle hinge in the fork, named as the wheels model names it."""
    r, b = semi
    wheel = fork.add_body(name=prefix + "front_wheel", pos=hub)
    wheel.add_joint(name=prefix + "front_wheel", type=mujoco.mjtJoint.mjJNT_HINGE, axis=(0, 1, 0))
    wheel.explicitinertial = True
    wheel.mass = w.wheel_mass_kg
    wheel.ipos = (0.0, 0.0, 0.0)
    i_spin, i_diam = w.wheel_spin_inertia_kg_m2, w.wheel_diametral_inertia_kg_m2
    wheel.inertia = (i_diam, i_spin, i_diam)
    tyre = spec.find_default(prefix + "tyre")
    wheel.add_geom(
        tyre,
        name=prefix + "front_tyre",
        type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
        size=(r, b, r),
        material=prefix + "tyre",
    )
    wheel.add_geom(
        name=prefix + "front_spoke",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=(0.012, b + 0.002, 0.85 * r),
        material=prefix + "mark",
    )


def steerable_spec(
    params: BikeParameters | None = None,
    wheels: WheelParameters | None = None,
    geometry: SteerGeometry | None = None,
) -> mujoco.MjSpec:
    """The spec of one steerable bicycle (defaults: Table I, the documented wheels and
    :class:`SteerGeometry`)."""
    p, w = bike_or_default(params), wheels or WheelParameters()
    spec = _wheels_document(p, w)
    spec.modelname = "sbtwb_steer"
    add_steerable_bicycle(spec, p, w, geometry or SteerGeometry())
    return spec


def steerable_batch_spec(
    params: list[BikeParameters],
    wheels: list[WheelParameters],
    geometry: SteerGeometry | None = None,
) -> mujoco.MjSpec:
    """``len(params)`` steerable bicycles, names prefixed ``b0/``, ``b1/``, ... (the first one's
    document and floor; no payload bodies), as :func:`~sbtwb_sim.physics.wheels_build.
    wheels_batch_spec`."""
    spec = _wheels_document(params[0], wheels[0])
    spec.modelname = "sbtwb_steer"
    for i, (p, w) in enumerate(zip(params, wheels, strict=True)):
        add_steerable_bicycle(
            spec, p, w, geometry or SteerGeometry(), prefix=f"b{i}/", payload=False
        )
    return spec


def load_steerable_model(
    params: BikeParameters | None = None,
    wheels: WheelParameters | None = None,
    geometry: SteerGeometry | None = None,
    *,
    supply_v: float | None = None,
) -> mujoco.MjModel:
    """Compile one steerable bicycle; the motor bounded by ``supply_v`` [V] (None: not)."""
    return set_supply(steerable_spec(params, wheels, geometry).compile(), supply_v)


class SteerableIndex(WheelsIndex):
    """:class:`~sbtwb_sim.physics.wheels_build.WheelsIndex` and the steering's addresses.

    Attributes
    ----------
    steer_qpos, steer_dof : int
        ``qpos`` and ``qvel`` addresses of the ``steer`` hinge.
    steer_servo : int
        Actuator id of the steering servo (its ``ctrl`` is the steer target [rad]).
    fork : int
        Body id of the fork.
    """

    def __init__(self, model: mujoco.MjModel, prefix: str = "") -> None:
        super().__init__(model, prefix)
        steer = model.joint(prefix + "steer")
        self.steer_qpos = int(steer.qposadr[0])
        self.steer_dof = int(steer.dofadr[0])
        self.steer_servo = int(model.actuator(prefix + "steer_servo").id)
        self.fork = int(model.body(prefix + "fork").id)
