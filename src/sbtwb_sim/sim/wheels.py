"""The bicycle on its wheels: a free-body MuJoCo model with floor contact.

The committed file is ``models/sbtwb_wheels.xml``.

The hinge model (:mod:`sbtwb_sim.sim.model`) hinges the frame to the world on the ground contact
line, so MuJoCo integrates exactly the paper's 3-state ODE. This model lets the bicycle stand on
two wheels on a floor instead; the generator :func:`wheels_mjcf_xml` writes it from
:class:`~sbtwb_sim.plant.BikeParameters` plus :class:`WheelParameters`, and the committed
``models/sbtwb_wheels.xml`` is ``wheels_mjcf_xml()`` (a test checks it).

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
- Tyres: each wheel's collision geom is an oblate spheroid (MuJoCo ellipsoid) with semi-axes
  ``(r, b, r)``, ``b = sqrt(rho r)``: a body of revolution about the axle with rolling radius r
  whose meridian has the curvature radius ``rho = b^2 / r`` at the tread (the tyre's crown
  radius). MuJoCo has no torus; off the tread the spheroid's crown radius grows slowly (``1.04
  rho`` at 10 deg of lean, ``1.18 rho`` at 20 deg for the defaults), a torus would keep ``rho``.
- Contact: MuJoCo soft contacts between the tyres and the floor plane only (collision bits: a
  tyre never touches another tyre, so several bicycles can share one model), elliptic friction cone,
  ``condim = 3`` (sliding friction ``mu``, no torsional or rolling friction), ``solref =
  (timeconst, dampratio)`` and ``solimp`` from :class:`WheelParameters`.
- The ``flywheel`` body, the ``payload`` body, the ``imu`` site, the dcmotor ``motor`` and the
  sensors ``imu_accel``, ``imu_gyro``, ``wheel_angle``, ``wheel_speed``, ``motor_force`` are the
  hinge model's. The true tilt has no joint here: :func:`roll_state` reads theta, theta_dot and
  phi_dot from the free joint's quaternion and angular velocity (sensors ``frame_quat``,
  ``frame_angvel`` give the same).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import mujoco
import numpy as np

from ..errors import InputError
from ..paths import models_dir
from ..plant import BikeParameters, bike_or_default
from .config import SimConfig
from .model import (
    ASSETS_XML,
    GEOMETRY,
    SUPPLY_V,
    TIMESTEP_S,
    _f,
    _inertia_texts,
    _set_supply,
    _v,
    body_id,
    flywheel_body_xml,
    frame_geom_lines,
)
from .result import RunResult
from .wheel_parameters import WheelParameters

__all__ = [
    "WHEELS_MODEL_PATH",
    "WHEELS_SENSOR_NAMES",
    "WheelParameters",
    "WheelsIndex",
    "WheelsModel",
    "frame_mass_properties",
    "load_wheels_model",
    "load_wheels_model_file",
    "place_upright",
    "roll_state",
    "roll_states",
    "spheroid_crown_radius",
    "tyre_semi_axes",
    "tyre_track",
    "wheels_mjcf_xml",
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


def tyre_semi_axes(wheels: WheelParameters) -> tuple[float, float]:
    """(rolling radius r, axial semi-axis b = sqrt(rho r)) of the tyre spheroid [m]."""
    r = wheels.wheel_radius_m
    return r, math.sqrt(wheels.crown_radius_m * r)


def spheroid_crown_radius(wheels: WheelParameters, lean_rad: float) -> float:
    """The tyre spheroid's crown radius at the contact point when leaning by ``lean_rad`` [m].

    The meridian is the ellipse ``(r cos t, b sin t)``; its normal makes the angle ``lean`` with the
    radial direction when ``tan t = (b / r) tan(lean)``, and the curvature radius there is
    ``(r^2 sin^2 t + b^2 cos^2 t)^(3/2) / (r b)`` (``b^2 / r = rho`` at lean 0).
    """
    r, b = tyre_semi_axes(wheels)
    t = math.atan((b / r) * math.tan(lean_rad))
    return (r**2 * math.sin(t) ** 2 + b**2 * math.cos(t) ** 2) ** 1.5 / (r * b)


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


def _wheel_body(name: str, x: float, wheels: WheelParameters) -> str:
    r, b = tyre_semi_axes(wheels)
    mw = wheels.wheel_mass_kg
    i_s, i_d = wheels.wheel_spin_inertia_kg_m2, wheels.wheel_diametral_inertia_kg_m2
    return f"""      <body name="{name}_wheel" pos="{_v(x, 0, r)}">
        <joint name="{name}_wheel" type="hinge" axis="0 1 0" pos="0 0 0"/>
        <inertial pos="0 0 0" mass="{_f(mw)}" diaginertia="{_v(i_d, i_s, i_d)}"/>
        <geom name="{name}_tyre" class="tyre" type="ellipsoid" size="{_v(r, b, r)}"
              material="tyre"/>
        <geom name="{name}_hub" type="cylinder" size="{_v(0.03, b + 0.005)}" euler="90 0 0"
              material="metal"/>
        <geom name="{name}_spoke" type="box" size="{_v(0.012, b + 0.002, 0.85 * r)}"
              material="mark"/>
      </body>
"""


def wheels_mjcf_xml(
    params: BikeParameters | None = None, wheels: WheelParameters | None = None
) -> str:
    """The MJCF text of the bicycle on its wheels.

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I.
    wheels : WheelParameters, optional
        Defaults to :class:`WheelParameters`'s documented values.

    Returns
    -------
    str
        A complete MJCF document; ``models/sbtwb_wheels.xml`` is ``wheels_mjcf_xml()``.
    """
    p = bike_or_default(params)
    w = wheels or WheelParameters()
    mass, height, roll_inertia = frame_mass_properties(p, w)
    frame_inertia, _ = _inertia_texts(p)
    _, i_pitch, i_yaw = (float(s) for s in frame_inertia.split())
    # The pitch and yaw moments of the frame: the hinge model's guess less the wheels' share
    # (they do not enter the roll dynamics at rest; kept positive).
    hub_x = w.wheelbase_m / 2
    r = w.wheel_radius_m
    wheel_pitch = w.wheel_spin_inertia_kg_m2 + w.wheel_mass_kg * (hub_x**2 + (r - p.h1) ** 2)
    wheel_yaw = w.wheel_diametral_inertia_kg_m2 + w.wheel_mass_kg * hub_x**2
    i_pitch = max(i_pitch - 2 * wheel_pitch, 0.5 * i_pitch)
    i_yaw = max(i_yaw - 2 * wheel_yaw, 0.5 * i_yaw)
    fg = "\n        ".join(frame_geom_lines(p, wheels=False))
    imu_h = GEOMETRY["imu_height_m"]
    tc, zeta, d = w.contact_timeconst_s, w.contact_dampratio, w.contact_impedance
    contact = (
        f'condim="3" friction="{_v(w.friction, 0, 0)}" solref="{_v(tc, zeta)}" '
        f'solimp="{_v(d, d, 0.001, 0.5, 2)}"'
    )
    return f"""<!--
  sbtwb_wheels: the bicycle of Trung et al. 2025 (ETASR 15(1) 20484) on two wheels on a floor.
  GENERATED by sbtwb_sim.sim.wheels.wheels_mjcf_xml() from BikeParameters and WheelParameters:
  do not edit.
  Parameters: {", ".join(f"{k}={v!r}" for k, v in p.to_dict().items())}
  Wheels: {", ".join(f"{k}={v!r}" for k, v in w.model_dict().items())}
  The frame is a free body; theta (its roll, read from the quaternion) > 0 leans the bicycle
  towards +y; phi (joint flywheel) is the flywheel's rotation relative to the frame. Steering is
  locked. Tyres: spheroids with rolling radius wheel_radius_m and crown radius crown_radius_m.
-->
<mujoco model="sbtwb_wheels">
  <compiler angle="degree" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(TIMESTEP_S)}" integrator="RK4" gravity="{_v(0, 0, -p.g)}" cone="elliptic">
    <flag autoreset="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
{ASSETS_XML}  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <default class="tyre">
      <geom contype="2" conaffinity="1" {contact}/>
    </default>
  </default>
  <worldbody>
    <!-- collision bits: a tyre (contype 2, conaffinity 1) touches only the floor (contype 1,
         conaffinity 2), never another tyre: bicycles sharing one model do not collide -->
    <geom name="ground" type="plane" size="10 3 0.01" material="ground" group="0" contype="1"
          conaffinity="2" {contact}/>
    <light name="sun" pos="0 -1 3" dir="0 0.3 -1" directional="true"/>
    <camera name="side" pos="0 -2.6 0.6" xyaxes="1 0 0 0 0.2 1"/>
    <camera name="rear" pos="-2.6 0 0.6" xyaxes="0 -1 0 0.2 0 1"/>
    <body name="frame" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="{_v(0, 0, height)}" mass="{_f(mass)}"
                diaginertia="{_v(roll_inertia, i_pitch, i_yaw)}"/>
      <site name="imu" pos="{_v(0, 0, imu_h)}" size="0.015 0.01 0.004" type="box" rgba="0 0.6 0 1"/>
      <site name="contact" pos="0 0 0" size="0.01"/>
        {fg}
{flywheel_body_xml(p)}{_wheel_body("rear", -hub_x, w)}{_wheel_body("front", hub_x, w)}\
      <body name="payload" pos="0 0 0">
        <!-- group 3: hidden; where a load sits (the loop carries it in the frame body) -->
        <geom name="payload_box" type="box" size="0.05 0.05 0.05" material="payload" group="3"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- The hinge model's voltage-driven DC motor on the flywheel joint (see models/sbtwb.xml). -->
    <dcmotor name="motor" joint="flywheel" gear="{_f(p.a)}" motorconst="{_v(p.Km, p.Ke)}"
             resistance="{_f(p.R)}" ctrlrange="{_v(-SUPPLY_V, SUPPLY_V)}"/>
    <!-- Rear-wheel speed servo [rad/s] for rolling forward; kv = 0 (a free wheel) by default. -->
    <velocity name="rear_drive" joint="rear_wheel" kv="0"/>
  </actuator>
  <sensor>
    <accelerometer name="imu_accel" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <jointpos name="wheel_angle" joint="flywheel"/>
    <jointvel name="wheel_speed" joint="flywheel"/>
    <actuatorfrc name="motor_force" actuator="motor"/>
    <framequat name="frame_quat" objtype="body" objname="frame"/>
    <frameangvel name="frame_angvel" objtype="body" objname="frame"/>
    <jointvel name="rear_wheel_speed" joint="rear_wheel"/>
    <jointvel name="front_wheel_speed" joint="front_wheel"/>
  </sensor>
</mujoco>
"""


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
    xml = wheels_mjcf_xml(params, wheels)
    return _set_supply(mujoco.MjModel.from_xml_string(xml), supply_v)


def load_wheels_model_file(
    path: str | Path = WHEELS_MODEL_PATH, *, supply_v: float | None = SUPPLY_V
) -> mujoco.MjModel:
    """Compile an MJCF file of the bicycle on its wheels (default ``models/sbtwb_wheels.xml``)."""
    return _set_supply(mujoco.MjModel.from_xml_path(str(path)), supply_v)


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
        The flywheel hinge (as :class:`~sbtwb_sim.sim.model.ModelIndex`).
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
    theta, theta_dot = _roll(
        q[..., 0], q[..., 1], q[..., 2], q[..., 3], om[..., 0], om[..., 1], om[..., 2]
    )
    return theta, theta_dot, v[..., index.wheel_dof].copy()


def _roll(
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


def tyre_track(
    run: RunResult, wheels: WheelParameters | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Lateral slip [m] and lift [m] of the tyres over a wheels-model run, from its body poses.

    The contact point of a spheroid tyre leaning by theta lies ``sin(theta) cos(theta) (b^2 -
    r^2) / H`` to the side of the hub, ``H = sqrt(r^2 cos^2 + b^2 sin^2)`` below it. Rolling on
    the crown without slip moves it by the meridian's arc length from the tread to the contact
    point; the *slip* is its lateral position less that arc (mean of the two wheels), from its
    value at the start. The *lift*
    is the rear hub's height less ``H`` (above zero: the tyre is off the floor; the rest sink is a
    few micrometres below zero).

    Parameters
    ----------
    run : RunResult
        A run of the wheels model (its ``body_names`` hold ``rear_wheel`` and ``front_wheel``).
    wheels : WheelParameters, optional
        The run's wheels (defaults).
    """
    w = wheels or WheelParameters()
    names = list(run.body_names)
    rear, front = names.index("rear_wheel"), names.index("front_wheel")
    pos = np.asarray(run.body_pos_m, dtype=float)
    hub_y = 0.5 * (pos[:, rear, 1] + pos[:, front, 1])
    hub_z = pos[:, rear, 2]
    th = np.asarray(run.tilt_rad, dtype=float)
    r, b = tyre_semi_axes(w)
    s, c = np.sin(th), np.cos(th)
    height = np.sqrt(r**2 * c**2 + b**2 * s**2)
    contact_y = hub_y + s * c * (b**2 - r**2) / height
    t_end = np.arctan(b / r * np.tan(th))  # parametric angle of the contact point
    u = np.linspace(0.0, 1.0, 65)
    t = t_end[:, None] * u[None, :]
    speed = np.sqrt(r**2 * np.sin(t) ** 2 + b**2 * np.cos(t) ** 2)
    arc = np.trapezoid(speed, t, axis=1)
    track = contact_y - arc
    return track - track[0], hub_z - height


@functools.lru_cache(maxsize=64)
def rest_sink(params: BikeParameters, wheels: WheelParameters) -> float:
    """The settled rest penetration of one upright bicycle [m] (one model of its own, cached)."""
    model = load_wheels_model(params, wheels)
    return _settled_sink(model, WheelsIndex(model))


class WheelsModel:
    """The model kind ``"wheels"`` (:class:`sbtwb_sim.sim.model.HingeModel` has the protocol).

    - ``single(params, supply_v, wheels)``: one bicycle (:func:`load_wheels_model`);
    - ``build(params, supplies, configs)``: ``len(params)`` bicycles, each attached from its own
      MJCF (its ``config.wheels``) with the prefix ``b0/``, ``b1/``, ... into the first one's
      model (its options and floor hold for all); the tyres touch only the floor, so the
      bicycles never collide;
    - ``start(model, data, indices, configs)``: every bicycle at rest on its tyres at its tilt
      (:func:`place_upright`), rolling at ``wheels.forward_speed_m_s`` with the rear-wheel servo
      set when that is not 0;
    - ``reader(indices)``: theta and theta_dot from the free joints (the one read-out of the
      state, the formulas of :func:`roll_states`);
    - ``park(model, data, indices, rows)``: ended runs put back upright at rest on the floor;
    - ``state_addresses(indices)``: ``(quaternion qpos, roll dof, flywheel qpos, flywheel
      dof)``; theta itself is no qpos entry here.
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
        spec = mujoco.MjSpec.from_string(wheels_mjcf_xml(params[0], ws[0]))
        spec.delete(spec.body("frame"))
        for item in [*spec.actuators, *spec.sensors]:
            spec.delete(item)
        for i, (p, w) in enumerate(zip(params, ws, strict=True)):
            child = mujoco.MjSpec.from_string(wheels_mjcf_xml(p, w))
            # the picture's payload body: a load is carried by the frame (frame_inertial)
            child.delete(child.body("payload"))
            spec.worldbody.add_frame().attach_body(child.body("frame"), f"b{i}/", "")
        model = spec.compile()
        for i, supply in enumerate(supplies):
            _set_supply(model, supply, f"b{i}/motor")
        indices = [WheelsIndex(model, f"b{i}/") for i in range(len(params))]
        for ix, p in zip(indices, params, strict=True):
            ix.bike = p  # for the rest sink at the start
        return model, indices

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

    def reader(self, indices: list[WheelsIndex]) -> object:
        """``(qpos, qvel) -> (theta, theta_dot)`` of every bicycle (:func:`roll_states`)."""
        Q = np.array([ix.root_qpos + 3 for ix in indices], dtype=np.intp)
        W = np.array([ix.root_dof + 3 for ix in indices], dtype=np.intp)
        Q1, Q2, Q3, W1, W2 = Q + 1, Q + 2, Q + 3, W + 1, W + 2

        def read(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return _roll(qpos[Q], qpos[Q1], qpos[Q2], qpos[Q3], qvel[W], qvel[W1], qvel[W2])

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
    from dataclasses import replace

    g = float(-model.opt.gravity[2])
    return params if params.g == g else replace(params, g=g)
