"""The bicycle as a MuJoCo model: MJCF generated from :class:`~sbtwb_sim.plant.BikeParameters`.

One source of truth: :func:`mjcf_xml` writes the MJCF from the parameters, and the committed
``models/sbtwb.xml`` is ``mjcf_xml()`` of Table I (a test checks both that the file is current and
that the compiled masses, inertias, heights and motor constants equal the parameters).

Geometry (world frame, upright): the bicycle's length runs along x, z is up, y is lateral.

- ``frame`` (body) hangs on the hinge ``tilt`` on the ground contact line (the x axis). The hinge
  axis is ``-x``, so theta > 0 leans the bicycle towards +y: a lateral force along +y (a
  disturbance with ``force_n > 0``) increases theta, as :mod:`sbtwb_sim.sim.config` defines.
  Explicit inertial: m1 at height h1, I1 about the tilt axis through the centre of mass.
- ``flywheel`` (child body) on the hinge ``flywheel`` (phi, relative to the frame) with the same
  axis, at height h2: m2 on its axis, I2 about it. So the flywheel's absolute speed is
  theta_dot + phi_dot, as in the paper's flywheel equation.
- ``payload`` (child body of the frame, no joint, zero mass): where the picture puts a load. The
  simulation's own models (:func:`batch_xml`, for one bicycle too) leave it out and carry a load
  in the frame body itself (:func:`frame_inertial`): a body rigidly fixed to the frame is, for
  the dynamics, the same rigid body, and one body less makes ``mj_step`` about 20 % cheaper.
- ``motor``: MuJoCo's ``<dcmotor>`` on the flywheel joint, gear a, ``motorconst = "Km Ke"``,
  ``resistance = R``, voltage input, ``ctrlrange`` +-15 V. No inductance (Table I gives none and
  eq. (5) has no current state): the current is algebraic, i = (U - a K phi_dot) / R, and the
  actuator force (motor torque before the gear) is K i with K = sqrt(Km Ke).
- Sensors on the site ``imu`` of the frame (the MPU-6050): ``imu_accel``, ``imu_gyro``; the encoder
  ``wheel_angle`` (flywheel jointpos); the true tilt ``tilt_angle`` (jointpos) and rates.

Every geom is visual only (``contype = conaffinity = 0``) and, with ``inertiafromgeom="false"``,
massless: the inertia is exactly the explicit ``<inertial>`` elements. Contacts are off (the ground
contact is the hinge) and MuJoCo's auto-reset on a bad state is disabled, so an instability is seen
by the simulation (and reported as ``diverged``) instead of being silently reset.
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..paths import models_dir
from ..plant import BikeParameters, bike_or_default
from ..settings import SUPPLY_V, check_supply
from .config import SensorConfig

__all__ = [
    "ASSETS_XML",
    "GEOMETRY",
    "MODEL_KINDS",
    "MODEL_PATH",
    "SENSOR_NAMES",
    "SUPPLY_V",
    "TIMESTEP_S",
    "HingeModel",
    "ModelIndex",
    "batch_xml",
    "body_id",
    "flywheel_body_xml",
    "frame_geom_lines",
    "frame_inertial",
    "linearize",
    "load_model",
    "load_model_file",
    "mjcf_xml",
    "model_kind",
    "motor_constant",
    "register_model_kind",
    "strided",
]

MODEL_PATH: Path = models_dir() / "sbtwb.xml"
"""The committed MJCF of Table I (``models/sbtwb.xml``); its ``ctrlrange`` is the default supply
:data:`sbtwb_sim.settings.SUPPLY_V`, the motor's rated 15 V (Section II)."""

TIMESTEP_S = 0.0005
"""Default physics time step [s]."""

GEOMETRY = {
    "length_m": 1.19,
    "height_m": 0.5,
    "width_m": 0.4,
    "flywheel_diameter_m": 0.26,
    "wheel_radius_m": 0.2,
    "imu_height_m": SensorConfig().imu_height_m,
}
"""Visual size of the bicycle (Section II) and the IMU's default mounting height on the frame.

The IMU sits low, on the bottom bracket: its accelerometer also feels the tangential acceleration
``height * theta_ddot``, which at 0.3 m swamps the gravity reading under the paper's high-gain
controllers (see :mod:`sbtwb_sim.sim.sensors`). ``SensorConfig.imu_height_m`` moves it per run.
"""

SENSOR_NAMES = (
    "imu_accel",
    "imu_gyro",
    "wheel_angle",
    "tilt_angle",
    "tilt_rate",
    "wheel_speed",
    "motor_force",
)
"""The model's sensors, in ``sensordata`` order."""


def strided(addresses: np.ndarray) -> slice | np.ndarray:
    """The same selection as the integer array ``addresses``, as a slice where it is one.

    The batched loop reads and writes one address per bicycle every sample; N bicycles of one
    model usually sit at a constant stride, and a slice is a view that numpy walks several times
    faster than a gather through an index array. Reading through a slice gives a view: copy it
    where the source changes while the values are still needed.
    """
    a = np.asarray(addresses, dtype=np.intp).ravel()
    if a.size == 0:
        return a
    if a.size == 1:
        return slice(int(a[0]), int(a[0]) + 1)
    step = int(a[1] - a[0])
    if step > 0 and np.array_equal(a, a[0] + step * np.arange(a.size)):
        return slice(int(a[0]), int(a[-1]) + 1, step)
    return a


def _f(x: float) -> str:
    """A float as MJCF text: shortest round-trip repr (so parsing gives the same double)."""
    return repr(float(x))


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _inertia_texts(p: BikeParameters) -> tuple[str, str]:
    """``diaginertia`` texts of the frame (I1 about x) and of the flywheel (I2 about x)."""
    length = GEOMETRY["length_m"]
    # Frame principal moments: I1 about the tilt axis (Table I); the other two are a sensible guess
    # for a 1.19 m long frame (they do not enter the dynamics: both joints turn about x).
    i_long = p.m1 * length**2 / 12
    frame_inertia = _v(p.I1, i_long + 0.5 * p.I1, i_long)
    # Flywheel: I2 about its axis, a disc's diametral moments (3 cm thick) about the others.
    thick = 0.03
    i_diam = p.I2 / 2 + p.m2 * thick**2 / 12
    return frame_inertia, _v(p.I2, i_diam, i_diam)


def frame_geom_lines(p: BikeParameters, *, wheels: bool = True) -> list[str]:
    """The frame's visual geoms as MJCF lines (mass-free, collision-free: class default).

    Parameters
    ----------
    p : BikeParameters
        The bicycle (the flywheel height h2 places the motor and the tubes).
    wheels : bool
        Include the two wheels and hubs drawn on the frame (the hinge model); the wheels model
        (:mod:`sbtwb_sim.sim.wheels`) has them as bodies of their own.
    """
    geo = GEOMETRY
    length, height, width = geo["length_m"], geo["height_m"], geo["width_m"]
    rw = geo["wheel_radius_m"]
    rf = geo["flywheel_diameter_m"] / 2
    hub_x = length / 2 - rw  # wheel centres at +-hub_x, so the bike spans `length`
    h2 = p.h2
    tube = 0.015
    top = height - 0.08  # top tube height
    bar_x, bar_z = hub_x - 0.12, height - tube  # handlebar: its top is the bicycle's height
    # Visual geoms of the frame, all mass-free and collision-free (class "visual").
    geoms = [
        f'<geom name="rear_wheel" type="cylinder" size="{_v(rw, 0.02)}" pos="{_v(-hub_x, 0, rw)}" '
        f'euler="90 0 0" material="tyre"/>',
        f'<geom name="front_wheel" type="cylinder" size="{_v(rw, 0.02)}" pos="{_v(hub_x, 0, rw)}" '
        f'euler="90 0 0" material="tyre"/>',
        f'<geom name="rear_hub" type="cylinder" size="{_v(0.03, 0.03)}" pos="{_v(-hub_x, 0, rw)}" '
        f'euler="90 0 0" material="metal"/>',
        f'<geom name="front_hub" type="cylinder" size="{_v(0.03, 0.03)}" pos="{_v(hub_x, 0, rw)}" '
        f'euler="90 0 0" material="metal"/>',
        f'<geom name="chain_stay" type="capsule" size="{_f(tube)}" '
        f'fromto="{_v(-hub_x, 0, rw, 0, 0, h2 - rf - 0.02)}" material="paint"/>',
        f'<geom name="down_tube" type="capsule" size="{_f(tube)}" '
        f'fromto="{_v(0, 0, h2 - rf - 0.02, hub_x - 0.12, 0, top)}" material="paint"/>',
        f'<geom name="seat_tube" type="capsule" size="{_f(tube)}" '
        f'fromto="{_v(-0.2, 0, top, 0, 0, h2 - rf - 0.02)}" material="paint"/>',
        f'<geom name="seat_stay" type="capsule" size="{_f(tube)}" '
        f'fromto="{_v(-hub_x, 0, rw, -0.2, 0, top)}" material="paint"/>',
        f'<geom name="top_tube" type="capsule" size="{_f(tube)}" '
        f'fromto="{_v(-0.2, 0, top, hub_x - 0.12, 0, top)}" material="paint"/>',
        f'<geom name="fork" type="capsule" size="{_f(tube)}" '
        f'fromto="{_v(hub_x, 0, rw, bar_x, 0, bar_z)}" material="paint"/>',
        f'<geom name="handlebar" type="capsule" size="{_f(tube)}" '
        f'fromto="{_v(bar_x, -width / 2, bar_z, bar_x, width / 2, bar_z)}" '
        f'material="metal"/>',
        f'<geom name="seat" type="box" size="{_v(0.09, 0.05, 0.015)}" '
        f'pos="{_v(-0.2, 0, top + 0.02)}" '
        f'material="seat"/>',
        f'<geom name="motor_body" type="cylinder" size="{_v(0.035, 0.04)}" pos="{_v(0.09, 0, h2)}" '
        f'euler="0 90 0" material="motor"/>',
        f'<geom name="flywheel_mount" type="box" size="{_v(0.01, 0.02, rf / 2 + 0.02)}" '
        f'pos="{_v(-0.04, 0, h2 - rf / 2 - 0.02)}" material="metal"/>',
        f'<geom name="battery" type="box" size="{_v(0.08, 0.05, 0.03)}" '
        f'pos="{_v(-0.2, 0, top - 0.06)}" '
        f'material="battery"/>',
    ]
    if not wheels:
        geoms = [g for g in geoms if not re.match(r'<geom name="(rear|front)_(wheel|hub)"', g)]
    return geoms


ASSETS_XML = """  <asset>
    <material name="tyre" rgba="0.1 0.1 0.1 1"/>
    <material name="metal" rgba="0.7 0.7 0.75 1"/>
    <material name="paint" rgba="0.8 0.15 0.1 1"/>
    <material name="seat" rgba="0.2 0.2 0.2 1"/>
    <material name="motor" rgba="0.25 0.3 0.4 1"/>
    <material name="battery" rgba="0.2 0.45 0.2 1"/>
    <material name="flywheel" rgba="0.55 0.55 0.6 1"/>
    <material name="mark" rgba="1 0.85 0 1"/>
    <material name="payload" rgba="0.2 0.4 0.9 0.8"/>
    <material name="ground" rgba="0.6 0.65 0.6 1"/>
  </asset>
"""
"""The materials of the bicycle's MJCF (``<asset>`` block, indented for ``<mujoco>``)."""


def flywheel_body_xml(p: BikeParameters, *, picture: bool = True) -> str:
    """The ``flywheel`` body (hinge ``flywheel`` about -x at height h2 on the frame) as MJCF;
    without its geoms when not ``picture``."""
    rf = GEOMETRY["flywheel_diameter_m"] / 2
    _, fly_inertia = _inertia_texts(p)
    head = f"""      <body name="flywheel" pos="{_v(0, 0, p.h2)}">
        <joint name="flywheel" type="hinge" axis="-1 0 0" pos="0 0 0"/>
        <inertial pos="0 0 0" mass="{_f(p.m2)}" diaginertia="{fly_inertia}"/>
"""
    if not picture:
        return head + "      </body>\n"
    disc = _v(rf, 0.015)
    geoms = f"""        <geom name="flywheel_disc" type="cylinder" size="{disc}" euler="0 90 0"
              material="flywheel"/>
        <geom name="flywheel_hub" type="cylinder" size="{_v(0.025, 0.03)}" euler="0 90 0"
              material="metal"/>
        <geom name="flywheel_mark" type="box" size="{_v(0.018, 0.012, 0.03)}"
              pos="{_v(0, 0, rf - 0.035)}" material="mark"/>
      </body>
"""
    return head + geoms


def mjcf_xml(params: BikeParameters | None = None, *, picture: bool = True) -> str:
    """The MJCF text of the bicycle for the given parameters.

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I. Masses [kg], inertias [kg m^2], heights [m], motor constants
        [N m/A, V s/rad], resistance [ohm], gear [-], gravity [m/s^2].
    picture : bool
        With what only the picture needs (default): the geoms of the frame and the flywheel,
        the ``contact`` marker site and the ``payload`` body. Without them the dynamics, the
        IMU site and the sensors are the same (:func:`batch_xml`).

    Returns
    -------
    str
        A complete MJCF document; ``models/sbtwb.xml`` is ``mjcf_xml()``.
    """
    p = bike_or_default(params)
    imu_h = GEOMETRY["imu_height_m"]
    frame_inertia, _ = _inertia_texts(p)
    fg = "\n        ".join(frame_geom_lines(p)) if picture else ""
    contact = '<site name="contact" pos="0 0 0" size="0.01"/>' if picture else ""
    payload = (
        """      <body name="payload" pos="0 0 0">
        <!-- group 3: hidden; where a load sits (the loop carries it in the frame body) -->
        <geom name="payload_box" type="box" size="0.05 0.05 0.05" material="payload" group="3"/>
      </body>
"""
        if picture
        else ""
    )
    return f"""<!--
  sbtwb: the self-balancing two-wheeled bicycle of Trung et al. 2025 (ETASR 15(1) 20484).
  GENERATED by sbtwb_sim.sim.model.mjcf_xml() from sbtwb_sim.plant.BikeParameters: do not edit.
  Parameters: {", ".join(f"{k}={v!r}" for k, v in p.to_dict().items())}
  theta (joint tilt, axis -x) > 0 leans the bicycle towards +y; phi (joint flywheel) is the
  flywheel's rotation relative to the frame. Actuator: MuJoCo dcmotor, input = terminal voltage [V].
-->
<mujoco model="sbtwb">
  <compiler angle="degree" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(TIMESTEP_S)}" integrator="RK4" gravity="{_v(0, 0, -p.g)}">
    <flag contact="disable" autoreset="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
{ASSETS_XML}  <default>
    <geom contype="0" conaffinity="0" group="1"/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="2 2 0.01" material="ground" group="0"/>
    <light name="sun" pos="0 -1 3" dir="0 0.3 -1" directional="true"/>
    <camera name="side" pos="0 -2.6 0.6" xyaxes="1 0 0 0 0.2 1"/>
    <camera name="rear" pos="-2.6 0 0.6" xyaxes="0 -1 0 0.2 0 1"/>
    <body name="frame" pos="0 0 0">
      <joint name="tilt" type="hinge" axis="-1 0 0" pos="0 0 0"/>
      <inertial pos="{_v(0, 0, p.h1)}" mass="{_f(p.m1)}" diaginertia="{frame_inertia}"/>
      <site name="imu" pos="{_v(0, 0, imu_h)}" size="0.015 0.01 0.004" type="box" rgba="0 0.6 0 1"/>
      {contact}
        {fg}
{flywheel_body_xml(p, picture=picture)}{payload}    </body>
  </worldbody>
  <actuator>
    <!-- Voltage-driven DC motor on the flywheel joint: torque a K i, i = (U - a K phi_dot) / R,
         K = sqrt(Km Ke). No inductance: Table I gives none and eq. (5) has no current state
         (a winding of ~0.1 mH would add an electrical pole near R/L ~ 2700 rad/s, far above the
         loop's bandwidth and the 1 kHz sampling). -->
    <dcmotor name="motor" joint="flywheel" gear="{_f(p.a)}" motorconst="{_v(p.Km, p.Ke)}"
             resistance="{_f(p.R)}" ctrlrange="{_v(-SUPPLY_V, SUPPLY_V)}"/>
  </actuator>
  <sensor>
    <accelerometer name="imu_accel" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <jointpos name="wheel_angle" joint="flywheel"/>
    <jointpos name="tilt_angle" joint="tilt"/>
    <jointvel name="tilt_rate" joint="tilt"/>
    <jointvel name="wheel_speed" joint="flywheel"/>
    <actuatorfrc name="motor_force" actuator="motor"/>
  </sensor>
</mujoco>
"""


def load_model(
    params: BikeParameters | None = None, *, supply_v: float | None = SUPPLY_V
) -> mujoco.MjModel:
    """Compile the bicycle.

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I (then the model is exactly ``models/sbtwb.xml``).
    supply_v : float or None
        The motor's ``ctrlrange`` is +-supply_v [V]; None lifts it (the paper's ideal actuator).

    Returns
    -------
    mujoco.MjModel
    """
    return _set_supply(mujoco.MjModel.from_xml_string(mjcf_xml(params)), supply_v)


def load_model_file(
    path: str | Path = MODEL_PATH, *, supply_v: float | None = SUPPLY_V
) -> mujoco.MjModel:
    """Compile an MJCF file of the bicycle (by default the committed ``models/sbtwb.xml``).

    Parameters
    ----------
    path : str or Path
        The MJCF file.
    supply_v : float or None
        As in :func:`load_model`.
    """
    return _set_supply(mujoco.MjModel.from_xml_path(str(path)), supply_v)


def _set_supply(
    model: mujoco.MjModel, supply_v: float | None, actuator: str = "motor"
) -> mujoco.MjModel:
    """Set the motor's ctrlrange to +-supply_v [V], or lift it (None or inf)."""
    act = model.actuator(actuator).id
    supply_v = check_supply(supply_v, "supply_v")
    if supply_v is None:
        model.actuator_ctrllimited[act] = 0
        model.actuator_ctrlrange[act] = (0.0, 0.0)
    else:
        model.actuator_ctrllimited[act] = 1
        model.actuator_ctrlrange[act] = (-supply_v, supply_v)
    return model


class ModelIndex:
    """Integer addresses into ``MjData`` arrays, looked up once by name.

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled model.
    prefix : str
        The bicycle's name prefix in a model of several (``"b3/"``); ``""`` for one bicycle.

    Attributes
    ----------
    tilt_qpos, tilt_dof, wheel_qpos, wheel_dof : int
        ``qpos``/``qvel`` addresses of the two hinges.
    motor : int
        Actuator id.
    frame, flywheel : int
        Body ids.
    payload : int or None
        Body id of the ``payload`` (None in the simulation's own models, :func:`batch_xml`).
    imu_site : int
        Site id of the IMU.
    accel, gyro, wheel_angle, tilt_angle, tilt_rate, wheel_speed, motor_force : int
        ``sensordata`` addresses (the first of three for the vector sensors).
    """

    def __init__(self, model: mujoco.MjModel, prefix: str = "") -> None:
        self.prefix = prefix
        tilt, wheel = model.joint(prefix + "tilt"), model.joint(prefix + "flywheel")
        self.tilt_qpos = int(tilt.qposadr[0])
        self.tilt_dof = int(tilt.dofadr[0])
        self.wheel_qpos = int(wheel.qposadr[0])
        self.wheel_dof = int(wheel.dofadr[0])
        self.motor = int(model.actuator(prefix + "motor").id)
        self.imu_site = int(model.site(prefix + "imu").id)
        self.frame = int(model.body(prefix + "frame").id)
        self.flywheel = int(model.body(prefix + "flywheel").id)
        self.payload = body_id(model, prefix + "payload")
        adr = {name: int(model.sensor(prefix + name).adr[0]) for name in SENSOR_NAMES}
        self.accel = adr["imu_accel"]
        self.gyro = adr["imu_gyro"]
        self.wheel_angle = adr["wheel_angle"]
        self.tilt_angle = adr["tilt_angle"]
        self.tilt_rate = adr["tilt_rate"]
        self.wheel_speed = adr["wheel_speed"]
        self.motor_force = adr["motor_force"]


def motor_constant(params: BikeParameters | None = None) -> float:
    """The dcmotor's effective constant K = sqrt(Km Ke) [N m/A = V s/rad], as MuJoCo uses it.

    MuJoCo's dcmotor uses one constant for torque (K i) and back-EMF (K omega); with Km = Ke (Table
    I) it is both of them.
    """
    p = bike_or_default(params)
    return math.sqrt(p.Km * p.Ke)


def linearize(model: mujoco.MjModel, *, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time linearisation about the upright, by central differences of MuJoCo's dynamics.

    The states are ``[theta, theta_dot, phi_dot]`` (the flywheel angle phi is cyclic: nothing
    depends on it) and the input is the motor's terminal voltage U [V]. Each column perturbs one
    state or the input by ``+-eps`` about the rest state, runs ``mj_forward`` and reads ``qacc``.

    Parameters
    ----------
    model : mujoco.MjModel
        From :func:`load_model` (the ctrlrange is irrelevant here: U = +-eps).
    eps : float
        Perturbation [rad, rad/s, V].

    Returns
    -------
    A : ndarray, shape (3, 3)
        [1/s^2, 1/s ...] as eq. (5): ``d/dt [theta, theta_dot, phi_dot] = A x + B U``.
    B : ndarray, shape (3, 1)
        [rad/s^2 per V].
    """
    idx = ModelIndex(model)
    data = mujoco.MjData(model)

    def accel(theta: float, theta_dot: float, phi_dot: float, u: float) -> np.ndarray:
        mujoco.mj_resetData(model, data)
        data.qpos[idx.tilt_qpos] = theta
        data.qvel[idx.tilt_dof] = theta_dot
        data.qvel[idx.wheel_dof] = phi_dot
        data.ctrl[idx.motor] = u
        mujoco.mj_forward(model, data)
        return np.array([data.qacc[idx.tilt_dof], data.qacc[idx.wheel_dof]])

    A = np.zeros((3, 3))
    B = np.zeros((3, 1))
    A[0, 1] = 1.0  # d theta / dt = theta_dot (kinematics)
    for j in range(4):
        step = np.zeros(4)
        step[j] = eps
        col = (accel(*step) - accel(*(-step))) / (2 * eps)
        if j < 3:
            A[1:, j] = col
        else:
            B[1:, 0] = col
    return A, B


@functools.lru_cache(maxsize=64)
def _xml(params: BikeParameters, picture: bool = True) -> str:
    """:func:`mjcf_xml`, remembered for the bicycles of a batch that share parameters."""
    return mjcf_xml(params, picture=picture)


_IDLE_STAGES = (
    int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    | int(mujoco.mjtDisableBit.mjDSBL_SPRING)
    | int(mujoco.mjtDisableBit.mjDSBL_DAMPER)
    | int(mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS)
)


def body_id(model: mujoco.MjModel, name: str) -> int | None:
    """The id of a body, or None when the model has none of that name."""
    found = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    return int(found) if found >= 0 else None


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


_REFERENCE = re.compile(r'\b(name|joint|site|actuator)="([^"]+)"')
_BODY_START = '    <body name="frame"'
_BODY_END = "  </worldbody>"


def _bicycle_parts(xml: str, prefix: str) -> tuple[str, str, str]:
    """The frame's body tree, the motor and the sensors of :func:`mjcf_xml`, names prefixed."""
    body = xml[xml.index(_BODY_START) : xml.index(_BODY_END)]
    motor = xml[xml.index("<dcmotor ") : xml.index("/>", xml.index("<dcmotor ")) + 2]
    sensors = xml[xml.index("<sensor>") + len("<sensor>") : xml.index("</sensor>")]

    def rename(text: str) -> str:
        return _REFERENCE.sub(lambda m: f'{m.group(1)}="{prefix}{m.group(2)}"', text)

    return rename(body), rename(motor), rename(sensors)


def batch_xml(params: list[BikeParameters]) -> str:
    """The simulation's MJCF: one bicycle per parameter set, names prefixed ``b0/``, ``b1/``, ...

    Each bicycle is the body tree, motor and sensors of its own ``mjcf_xml(p, picture=False)``
    (so its masses, inertias, heights and motor constants are exactly those of a one-bicycle
    model); the options, assets and world of the first hold for all (gravity included). The
    bicycles never collide, so they are independent.

    What only the picture needs is left out: the geoms, the ``contact`` marker site and the
    ``payload`` body. The model takes its inertias from the ``<inertial>`` elements
    (``inertiafromgeom="false"``) and collisions are disabled, so the dynamics, the IMU site and
    the sensors are exactly the same, and ``mj_step`` skips their poses (together about 60 % of
    its cost for 256 bicycles, ``bench/bench_campaign.py``); a load is carried by the frame body
    itself (:func:`frame_inertial`). Recordings draw a one-bicycle picture model
    (:func:`load_model`).

    Parameters
    ----------
    params : list of BikeParameters
        One bicycle each.
    """
    head = _xml(params[0])
    texts = [_xml(p, False) for p in params]
    parts = [_bicycle_parts(text, f"b{i}/") for i, text in enumerate(texts)]
    start, end = head.index(_BODY_START), head.index(_BODY_END)
    text = head[:start] + "".join(b for b, _, _ in parts) + head[end:]
    a0 = text.index("<actuator>")
    a1 = text.index("</actuator>")
    text = (
        text[:a0] + "<actuator>\n    " + "\n    ".join(m for _, m, _ in parts) + "\n  " + text[a1:]
    )
    s0 = text.index("<sensor>")
    s1 = text.index("</sensor>")
    return text[:s0] + "<sensor>" + "".join(s for _, _, s in parts) + text[s1:]


class HingeModel:
    """The model kind ``"hinge"``: how to build N bicycles in one MjModel and read their state.

    A model kind is what the batched loop needs of a MuJoCo model (another kind, e.g. the
    bicycle on wheels, provides the same three methods and registers itself in
    :data:`MODEL_KINDS`):

    - ``build(params, supplies)``: one MjModel holding ``len(params)`` independent bicycles (no
      contact between them) and one :class:`ModelIndex` per bicycle: :func:`batch_xml`, the
      bicycles taken from their own MJCF (per-bicycle masses, inertias, heights, motor
      constants) with the prefixes ``b0/``, ``b1/``, ... into the model of the first (whose
      options, among them gravity ``g``, hold for all), without what only the picture needs
      (so one bicycle is the same model whatever the batch: its dynamics are
      :func:`load_model`'s, its load is carried by the frame, :func:`frame_inertial`).
    - ``single(params, supply)``: one bicycle as the picture shows it (:func:`load_model`);
      ``picture(params, config)`` the same for a run's configuration (what recordings draw).
    - ``state_addresses(indices)``: the ``qpos``/``qvel`` addresses of theta, theta_dot, phi and
      phi_dot of every bicycle (the one read-out of the state).

    and, for kinds whose tilt is not one joint coordinate (the wheels model's free frame,
    :class:`sbtwb_sim.sim.wheels.WheelsModel`), three more that the loop calls for every kind:

    - ``start(model, data, indices, configs)``: the initial state of every bicycle (at rest,
      tilted by its ``theta0_deg``);
    - ``reader(indices)``: a function ``(qpos, qvel) -> (theta, theta_dot)``, one entry per
      bicycle, the loop's read-out at every sample (and what the run records);
    - ``park(model, data, indices, rows)``: the bicycles whose run has ended, put at rest upright.

    ``build`` takes the configurations too (``configs``; the hinge needs none of them).
    """

    name = "hinge"

    def single(self, params: BikeParameters, supply_v: float | None) -> mujoco.MjModel:
        """One bicycle (:func:`load_model`)."""
        return load_model(params, supply_v=supply_v)

    def picture(self, params: BikeParameters, config: Any) -> mujoco.MjModel:
        """The one-bicycle model a recording draws for a run of ``config`` (a SimConfig)."""
        return self.single(params, config.loop.supply_v)

    def build(
        self,
        params: list[BikeParameters],
        supplies: list[float | None],
        configs: object = None,
    ) -> tuple[mujoco.MjModel, list[ModelIndex]]:
        """N bicycles (one too) in one model of :func:`batch_xml`, and the index of each."""
        model = mujoco.MjModel.from_xml_string(batch_xml(params))
        # The hinge model has no constraint (contacts off, no limits, no equality), no spring, no
        # damper and no friction loss: those stages of mj_step compute nothing here, and turning
        # them off leaves every number the same, bit for bit (about 7 % of mj_step).
        model.opt.disableflags |= _IDLE_STAGES
        for i, supply in enumerate(supplies):
            _set_supply(model, supply, f"b{i}/motor")
        return model, [ModelIndex(model, f"b{i}/") for i in range(len(params))]

    def state_addresses(self, indices: list[ModelIndex]) -> tuple[np.ndarray, ...]:
        """``(tilt_qpos, tilt_dof, wheel_qpos, wheel_dof)``, one int array each (per bicycle)."""
        return tuple(
            np.array([getattr(ix, key) for ix in indices], dtype=np.intp)
            for key in ("tilt_qpos", "tilt_dof", "wheel_qpos", "wheel_dof")
        )

    def start(
        self, model: mujoco.MjModel, data: mujoco.MjData, indices: list[ModelIndex], configs: list
    ) -> None:
        """Each tilt hinge at its ``theta0_deg``, everything else at rest (``data`` fresh)."""
        for ix, cfg in zip(indices, configs, strict=True):
            data.qpos[ix.tilt_qpos] = math.radians(cfg.theta0_deg)

    def reader(self, indices: list[ModelIndex]) -> Any:
        """``(qpos, qvel) -> (theta, theta_dot)``: the tilt hinges."""
        TQ, TD, _, _ = (strided(a) for a in self.state_addresses(indices))

        def read(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return qpos[TQ].copy(), qvel[TD].copy()

        return read

    def park(
        self, model: mujoco.MjModel, data: mujoco.MjData, indices: list[ModelIndex], rows: Any
    ) -> None:
        """Tilt and flywheel of these bicycles at rest at zero."""
        TQ, TD, WQ, WD = self.state_addresses(indices)
        data.qpos[TQ[rows]] = 0.0
        data.qpos[WQ[rows]] = 0.0
        data.qvel[TD[rows]] = 0.0
        data.qvel[WD[rows]] = 0.0


MODEL_KINDS: dict[str, HingeModel] = {"hinge": HingeModel()}
"""The model kinds by ``[simulation] model`` name."""


def register_model_kind(kind: HingeModel) -> None:
    """Make a model kind available as ``[simulation] model = kind.name`` (e.g. ``"wheels"``).

    ``kind`` provides ``name``, ``build``, ``single`` and ``state_addresses`` as
    :class:`HingeModel` does (its :class:`ModelIndex` fields name the same joints, actuator,
    bodies and sensors, with the bicycle's prefix).
    """
    from .config import MODELS

    MODEL_KINDS[kind.name] = kind
    if kind.name not in MODELS:
        MODELS.append(kind.name)


def model_kind(name: str) -> HingeModel:
    """The model kind of ``[simulation] model = name`` (the wheels kind registered on first use)."""
    if name == "wheels" and name not in MODEL_KINDS:
        from .wheels import WheelsModel

        register_model_kind(WheelsModel())  # type: ignore[arg-type]
    return MODEL_KINDS[name]
