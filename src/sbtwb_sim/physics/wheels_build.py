"""The bicycle on its wheels, built through MjSpec: a free body with floor contact.

The hinge model (:mod:`sbtwb_sim.physics.hinge`) hinges the frame to the world on the ground
contact line, so MuJoCo integrates exactly the paper's 3-state ODE. This model lets the bicycle
stand on two wheels on a floor instead; :func:`wheels_spec` builds it (through MjSpec, of the
pieces in :mod:`sbtwb_sim.physics.parts`) from :class:`~sbtwb_sim.plant.BikeParameters` plus
:class:`WheelParameters`, and the committed ``models/sbtwb_wheels.xml`` is its MJCF
(:func:`wheels_mjcf_xml` of the defaults).

Geometry and sign conventions are the hinge model's: x along the bicycle, z up, theta > 0 leans
towards +y.

- ``frame``: a free body (``freejoint`` ``root``), its origin on the floor midway between the
  contact points when upright. Its mass and inertia are Table I's ``m1``/``I1`` *less* the two
  wheels (``m1`` is the whole bicycle without the flywheel), its centre of mass placed so that the
  frame and the wheels together have their centre of mass at ``h1`` and the inertia ``I1`` about it.
  So at rest the wheels model carries exactly the hinge model's mass distribution.
- ``rear_wheel``/``front_wheel``: bodies on hinges about the wheel axle (y), at ``+-wheelbase/2``,
  hub height ``wheel_radius``. Steering is locked: the fork is part of the frame, so the front
  wheel's axle is fixed in the frame. Nothing drives the front wheel; the rear wheel has a velocity
  servo ``rear_drive`` (gain 0 = free wheel unless a run asks for a forward speed).
- Tyres: each wheel's collision geom is a spheroid with the rolling radius and the crown radius
  of :class:`WheelParameters` (:mod:`sbtwb_sim.physics.tyres`).
- Contact: MuJoCo soft contacts between the tyres and the floor plane only (collision bits: a
  tyre never touches another tyre, so several bicycles can share one model), elliptic friction cone,
  ``condim = 3`` (sliding friction ``mu``, no torsional or rolling friction), ``solref =
  (timeconst, dampratio)`` and ``solimp`` from :class:`WheelParameters`.
- The ``flywheel`` body, the ``payload`` body, the ``imu`` site, the dcmotor ``motor`` and the
  sensors ``imu_accel``, ``imu_gyro``, ``wheel_angle``, ``wheel_speed``, ``motor_force`` are the
  hinge model's. The true tilt has no joint here:
  :func:`sbtwb_sim.physics.wheels_pose.roll_state` reads theta, theta_dot and phi_dot from the
  free joint's quaternion and angular velocity (sensors ``frame_quat``, ``frame_angvel`` give the
  same).
"""

from __future__ import annotations

from pathlib import Path

import mujoco

from ..errors import InputError
from ..paths import models_dir
from ..plant import BikeParameters, bike_or_default
from ..settings import SUPPLY_V
from ..wheel_parameters import WheelParameters
from .parts import (
    add_contact_marker,
    add_flywheel,
    add_frame_geoms,
    add_imu_site,
    add_materials,
    add_motor,
    add_payload,
    add_sensor,
    bicycle_inertias,
    body_id,
    new_bicycle_spec,
    parameters_text,
    set_inertial,
    set_supply,
)
from .tyres import tyre_semi_axes

__all__ = [
    "WHEELS_MODEL_PATH",
    "WHEELS_SENSOR_NAMES",
    "WheelsIndex",
    "add_wheels_bicycle",
    "frame_mass_properties",
    "load_wheels_model",
    "load_wheels_model_file",
    "wheels_batch_spec",
    "wheels_mjcf_xml",
    "wheels_spec",
]

WHEELS_MODEL_PATH: Path = models_dir() / "sbtwb_wheels.xml"
"""The committed MJCF of the bicycle on its wheels (``models/sbtwb_wheels.xml``)."""

WHEELS_SENSOR_NAMES = (
    "imu_accel",
    "imu_gyro",
    "wheel_angle",
    "wheel_speed",
    "motor_force",
    "frame_quat",
    "frame_angvel",
    "rear_wheel_speed",
    "front_wheel_speed",
)
"""The wheels model's sensors, in ``sensordata`` order."""


def frame_mass_properties(
    params: BikeParameters, wheels: WheelParameters
) -> tuple[float, float, float]:
    """The frame body without the wheels: mass [kg], CoM height [m], roll inertia [kg m^2].

    Chosen so that frame + two wheels have Table I's ``m1``, centre of mass at ``h1`` and roll
    inertia ``I1`` about it (parallel-axis theorem).

    Raises
    ------
    InputError
        If the wheels take more mass or roll inertia than ``m1``/``I1`` hold.
    """
    mw, r = wheels.wheel_mass_kg, wheels.wheel_radius_m
    mass = params.m1 - 2 * mw
    if mass <= 0.0:
        raise InputError(
            f"two wheels must weigh less than m1 = {params.m1:g} kg",
            key="wheels.wheel_mass_kg",
            value=wheels.wheel_mass_kg,
        )
    height = (params.m1 * params.h1 - 2 * mw * r) / mass
    inertia = (
        params.I1
        - mass * (height - params.h1) ** 2
        - 2 * (wheels.wheel_diametral_inertia_kg_m2 + mw * (r - params.h1) ** 2)
    )
    if inertia <= 0.0:
        raise InputError(
            f"the wheels' roll inertia exceeds I1 = {params.I1:g} kg m^2",
            key="wheels.wheel_diametral_inertia_kg_m2",
            value=wheels.wheel_diametral_inertia_kg_m2,
        )
    return mass, height, inertia


_GROUND_SIZE_M = (10.0, 3.0, 0.01)

_GEOM = mujoco.mjtGeom
_SENSOR = mujoco.mjtSensor
_OBJECT = mujoco.mjtObj
_SENSORS = (  # name, type, object type, object
    ("imu_accel", _SENSOR.mjSENS_ACCELEROMETER, _OBJECT.mjOBJ_SITE, "imu"),
    ("imu_gyro", _SENSOR.mjSENS_GYRO, _OBJECT.mjOBJ_SITE, "imu"),
    ("wheel_angle", _SENSOR.mjSENS_JOINTPOS, _OBJECT.mjOBJ_JOINT, "flywheel"),
    ("wheel_speed", _SENSOR.mjSENS_JOINTVEL, _OBJECT.mjOBJ_JOINT, "flywheel"),
    ("motor_force", _SENSOR.mjSENS_ACTUATORFRC, _OBJECT.mjOBJ_ACTUATOR, "motor"),
    ("frame_quat", _SENSOR.mjSENS_FRAMEQUAT, _OBJECT.mjOBJ_BODY, "frame"),
    ("frame_angvel", _SENSOR.mjSENS_FRAMEANGVEL, _OBJECT.mjOBJ_BODY, "frame"),
    ("rear_wheel_speed", _SENSOR.mjSENS_JOINTVEL, _OBJECT.mjOBJ_JOINT, "rear_wheel"),
    ("front_wheel_speed", _SENSOR.mjSENS_JOINTVEL, _OBJECT.mjOBJ_JOINT, "front_wheel"),
)


def _comment(p: BikeParameters, w: WheelParameters) -> str:
    return f"""
  sbtwb_wheels: the bicycle of Trung et al. 2025 (ETASR 15(1) 20484) on two wheels on a floor.
  GENERATED by sbtwb_sim.physics.wheels_build.wheels_mjcf_xml() from BikeParameters and
  WheelParameters: do not edit.
  Parameters: {parameters_text(p.to_dict())}
  Wheels: {parameters_text(w.model_dict())}
  The frame is a free body; theta (its roll, read from the quaternion) > 0 leans the bicycle
  towards +y; phi (joint flywheel) is the flywheel's rotation relative to the frame. Steering is
  locked. Tyres: spheroids with rolling radius wheel_radius_m and crown radius crown_radius_m.
  Collision bits: a tyre (contype 2, conaffinity 1) touches only the floor (contype 1,
  conaffinity 2), never another tyre: bicycles sharing one model do not collide. The motor is the
  hinge model's (see models/sbtwb.xml); rear_drive is the rear wheel's speed servo [rad/s] for
  rolling forward, kv = 0 (a free wheel) by default.
"""


def _set_contact(geom: mujoco.MjsGeom, w: WheelParameters) -> None:
    """Tyre-floor contact: sliding friction only, ``solref``/``solimp`` of the parameters."""
    d = w.contact_impedance
    geom.condim = 3
    geom.friction = (w.friction, 0.0, 0.0)
    geom.solref = (w.contact_timeconst_s, w.contact_dampratio)
    geom.solimp = (d, d, 0.001, 0.5, 2.0)


def _frame_moments(p: BikeParameters, w: WheelParameters, roll: float) -> tuple[float, ...]:
    """The frame body's principal moments: its roll inertia, and the hinge model's pitch and yaw
    guesses less the wheels' share (they do not enter the roll dynamics at rest; kept
    positive) [kg m^2]."""
    (_, i_pitch, i_yaw), _ = bicycle_inertias(p)
    hub_x = w.wheelbase_m / 2
    r = w.wheel_radius_m
    wheel_pitch = w.wheel_spin_inertia_kg_m2 + w.wheel_mass_kg * (hub_x**2 + (r - p.h1) ** 2)
    wheel_yaw = w.wheel_diametral_inertia_kg_m2 + w.wheel_mass_kg * hub_x**2
    i_pitch = max(i_pitch - 2 * wheel_pitch, 0.5 * i_pitch)
    i_yaw = max(i_yaw - 2 * wheel_yaw, 0.5 * i_yaw)
    return roll, i_pitch, i_yaw


def _add_wheel(
    frame: mujoco.MjsBody,
    side: str,
    x: float,
    w: WheelParameters,
    tyre: mujoco.MjsDefault,
    prefix: str,
) -> None:
    """The ``side`` wheel on its axle hinge (y) at ``x``: its tyre spheroid, hub and spoke."""
    r, b = tyre_semi_axes(w)
    name = f"{prefix}{side}"
    wheel = frame.add_body(name=name + "_wheel", pos=(x, 0.0, r))
    wheel.add_joint(name=name + "_wheel", type=mujoco.mjtJoint.mjJNT_HINGE, axis=(0, 1, 0))
    i_spin, i_diam = w.wheel_spin_inertia_kg_m2, w.wheel_diametral_inertia_kg_m2
    set_inertial(wheel, w.wheel_mass_kg, (0.0, 0.0, 0.0), (i_diam, i_spin, i_diam))
    wheel.add_geom(
        tyre,
        name=name + "_tyre",
        type=_GEOM.mjGEOM_ELLIPSOID,
        size=(r, b, r),
        material=prefix + "tyre",
    )
    wheel.add_geom(
        name=name + "_hub",
        type=_GEOM.mjGEOM_CYLINDER,
        size=(0.03, b + 0.005, 0.0),
        euler=(90.0, 0.0, 0.0),
        material=prefix + "metal",
    )
    spoke = (0.012, b + 0.002, 0.85 * r)
    wheel.add_geom(
        name=name + "_spoke", type=_GEOM.mjGEOM_BOX, size=spoke, material=prefix + "mark"
    )


def add_wheels_bicycle(
    spec: mujoco.MjSpec,
    p: BikeParameters,
    w: WheelParameters,
    *,
    prefix: str = "",
    payload: bool = True,
) -> None:
    """One bicycle on its wheels into ``spec``: bodies, actuators and sensors, names prefixed.

    A bicycle with a prefix brings its own materials (named with it) and its own tyre class
    (its contact). ``payload``: with the ``payload`` body, where the picture puts a load (the
    simulation carries a load in the frame body).
    """
    if prefix:
        add_materials(spec, prefix)
    tyre = spec.add_default(prefix + "tyre", spec.default)
    tyre.geom.contype = 2
    tyre.geom.conaffinity = 1
    _set_contact(tyre.geom, w)
    mass, height, roll_inertia = frame_mass_properties(p, w)
    frame = spec.worldbody.add_body(name=prefix + "frame")
    frame.add_freejoint(name=prefix + "root")
    set_inertial(frame, mass, (0.0, 0.0, height), _frame_moments(p, w, roll_inertia))
    add_imu_site(frame, prefix)
    add_contact_marker(frame, prefix)
    add_frame_geoms(frame, p, prefix=prefix, wheels=False)
    add_flywheel(frame, p, prefix=prefix)
    _add_wheel(frame, "rear", -w.wheelbase_m / 2, w, tyre, prefix)
    _add_wheel(frame, "front", w.wheelbase_m / 2, w, tyre, prefix)
    if payload:
        add_payload(frame, prefix)
    add_motor(spec, p, prefix)
    drive = spec.add_actuator(name=prefix + "rear_drive", target=prefix + "rear_wheel")
    drive.trntype = mujoco.mjtTrn.mjTRN_JOINT
    drive.set_to_velocity(kv=0.0)
    for name, kind, objtype, target in _SENSORS:
        add_sensor(spec, prefix + name, kind, objtype, prefix + target)


def _wheels_document(p: BikeParameters, w: WheelParameters) -> mujoco.MjSpec:
    """The document and world of the wheels model (the floor's contact that of ``w``)."""
    spec, ground = new_bicycle_spec(
        "sbtwb_wheels", p, comment=_comment(p, w), contacts=True, ground_size=_GROUND_SIZE_M
    )
    ground.contype = 1
    ground.conaffinity = 2
    _set_contact(ground, w)
    return spec


def wheels_spec(
    params: BikeParameters | None = None, wheels: WheelParameters | None = None
) -> mujoco.MjSpec:
    """The spec of one bicycle on its wheels.

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I.
    wheels : WheelParameters, optional
        Defaults to :class:`WheelParameters`'s documented values.

    Raises
    ------
    InputError
        If the wheels take more mass or roll inertia than the bicycle has
        (:func:`frame_mass_properties`).
    """
    p = bike_or_default(params)
    w = wheels or WheelParameters()
    spec = _wheels_document(p, w)
    add_wheels_bicycle(spec, p, w)
    return spec


def wheels_mjcf_xml(
    params: BikeParameters | None = None, wheels: WheelParameters | None = None
) -> str:
    """The MJCF text of :func:`wheels_spec`; ``models/sbtwb_wheels.xml`` is
    ``wheels_mjcf_xml()``."""
    return wheels_spec(params, wheels).to_xml()


def wheels_batch_spec(params: list[BikeParameters], wheels: list[WheelParameters]) -> mujoco.MjSpec:
    """``len(params)`` bicycles on their wheels, names prefixed ``b0/``, ``b1/``, ...

    The document and floor of the first bicycle hold for all (gravity and the floor's contact
    included); each bicycle has its own parameters and tyres. The tyres touch only the floor, so
    the bicycles never collide. The ``payload`` bodies are left out (a load is carried by the
    frame body).
    """
    spec = _wheels_document(params[0], wheels[0])
    for i, (p, w) in enumerate(zip(params, wheels, strict=True)):
        add_wheels_bicycle(spec, p, w, prefix=f"b{i}/", payload=False)
    return spec


def load_wheels_model(
    params: BikeParameters | None = None,
    wheels: WheelParameters | None = None,
    *,
    supply_v: float | None = SUPPLY_V,
) -> mujoco.MjModel:
    """Compile the bicycle on its wheels (the committed file for the defaults).

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I.
    wheels : WheelParameters, optional
        Defaults to the documented values.
    supply_v : float or None
        The motor's ``ctrlrange`` is +-supply_v [V]; None lifts it.
    """
    return set_supply(wheels_spec(params, wheels).compile(), supply_v)


def load_wheels_model_file(
    path: str | Path = WHEELS_MODEL_PATH, *, supply_v: float | None = SUPPLY_V
) -> mujoco.MjModel:
    """Compile an MJCF file of the bicycle on its wheels (default ``models/sbtwb_wheels.xml``)."""
    return set_supply(mujoco.MjModel.from_xml_path(str(path)), supply_v)


class WheelsIndex:
    """Integer addresses into ``MjData`` arrays of the wheels model, looked up once by name.

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled model.
    prefix : str
        The bicycle's name prefix in a model of several (``"b3/"``); ``""`` for one bicycle.

    Attributes
    ----------
    root_qpos, root_dof : int
        ``qpos`` (position xyz, then quaternion wxyz) and ``qvel`` (linear velocity in the world
        frame, then angular velocity in the frame's own axes) addresses of the free joint.
    wheel_qpos, wheel_dof : int
        The flywheel hinge (as :class:`~sbtwb_sim.physics.hinge.ModelIndex`).
    rear_dof, front_dof : int
        ``qvel`` addresses of the wheel hinges.
    motor, drive : int
        Actuator ids of the dcmotor and of the rear-wheel speed servo.
    frame, flywheel, payload, rear_wheel, front_wheel : int
        Body ids (``payload`` None in the simulation's models, which leave it out).
    imu_site : int
        Site id of the IMU.
    frame_com_height_m : float
        Height of the frame body's centre of mass above its origin [m] (below ``h1``: the wheels
        are separate bodies); the point where ``xfrc_applied`` acts.
    accel, gyro, wheel_angle, wheel_speed, motor_force : int
        ``sensordata`` addresses (the first of three for the vector sensors).
    rear_tyre, front_tyre, ground : int
        Geom ids (for reading the contacts).
    """

    def __init__(self, model: mujoco.MjModel, prefix: str = "") -> None:
        self.prefix = prefix
        x = prefix
        root, fly = model.joint(x + "root"), model.joint(x + "flywheel")
        self.root_qpos = int(root.qposadr[0])
        self.root_dof = int(root.dofadr[0])
        self.wheel_qpos = int(fly.qposadr[0])
        self.wheel_dof = int(fly.dofadr[0])
        self.rear_dof = int(model.joint(x + "rear_wheel").dofadr[0])
        self.front_dof = int(model.joint(x + "front_wheel").dofadr[0])
        self.motor = int(model.actuator(x + "motor").id)
        self.drive = int(model.actuator(x + "rear_drive").id)
        self.imu_site = int(model.site(x + "imu").id)
        self.frame = int(model.body(x + "frame").id)
        self.flywheel = int(model.body(x + "flywheel").id)
        self.payload = body_id(model, x + "payload")
        self.rear_wheel = int(model.body(x + "rear_wheel").id)
        self.front_wheel = int(model.body(x + "front_wheel").id)
        self.frame_com_height_m = float(model.body_ipos[self.frame, 2])
        adr = {name: int(model.sensor(x + name).adr[0]) for name in WHEELS_SENSOR_NAMES}
        self.accel = adr["imu_accel"]
        self.gyro = adr["imu_gyro"]
        self.wheel_angle = adr["wheel_angle"]
        self.wheel_speed = adr["wheel_speed"]
        self.motor_force = adr["motor_force"]
        self.rear_tyre = int(model.geom(x + "rear_tyre").id)
        self.front_tyre = int(model.geom(x + "front_tyre").id)
        self.ground = int(model.geom("ground").id)
