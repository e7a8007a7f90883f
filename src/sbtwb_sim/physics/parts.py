"""The pieces both model kinds are built of, through ``mujoco.MjSpec``.

Geometry (world frame, upright): the bicycle's length runs along x, z is up, y is lateral. Both
kinds (:mod:`~sbtwb_sim.physics.hinge`, :mod:`~sbtwb_sim.physics.wheels`) share:

- the document: compiler (angles in degrees, ``inertiafromgeom="false"``, automatic limits),
  RK4 at :data:`TIMESTEP_S`, gravity ``-g`` along z, MuJoCo's auto-reset on a bad state
  disabled (an instability is seen by the simulation and reported as ``diverged`` instead of
  being silently reset), the materials, the visual-only geom default, ground, light and cameras
  (:func:`new_bicycle_spec`);
- the frame's visual geoms (:func:`add_frame_geoms`), the IMU site (:func:`add_imu_site`), the
  ``flywheel`` body on its hinge (:func:`add_flywheel`), the ``payload`` body where the picture
  puts a load (:func:`add_payload`);
- the voltage-driven DC motor on the flywheel joint (:func:`add_motor`) and its supply
  (:func:`set_supply`);
- the hinge model's principal moments of the frame and the flywheel (:func:`bicycle_inertias`).

Every geom is visual only (``contype = conaffinity = 0`` by default) and, with
``inertiafromgeom="false"``, massless: the inertia is exactly the explicit inertials. Names carry
the bicycle's prefix (``""`` for one bicycle, ``"b3/"`` in a model of several).
"""

from __future__ import annotations

import mujoco

from ..plant import BikeParameters
from ..settings import SUPPLY_V, SensorConfig, check_supply

__all__ = [
    "GEOMETRY",
    "MATERIALS",
    "TIMESTEP_S",
    "add_flywheel",
    "add_frame_geoms",
    "add_imu_site",
    "add_materials",
    "add_motor",
    "add_payload",
    "add_sensor",
    "bicycle_inertias",
    "body_id",
    "new_bicycle_spec",
    "parameters_text",
    "set_supply",
]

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
controllers (see :mod:`sbtwb_sim.sensors`). ``SensorConfig.imu_height_m`` moves it per run.
"""

MATERIALS: tuple[tuple[str, tuple[float, float, float, float]], ...] = (
    ("tyre", (0.1, 0.1, 0.1, 1.0)),
    ("metal", (0.7, 0.7, 0.75, 1.0)),
    ("paint", (0.8, 0.15, 0.1, 1.0)),
    ("seat", (0.2, 0.2, 0.2, 1.0)),
    ("motor", (0.25, 0.3, 0.4, 1.0)),
    ("battery", (0.2, 0.45, 0.2, 1.0)),
    ("flywheel", (0.55, 0.55, 0.6, 1.0)),
    ("mark", (1.0, 0.85, 0.0, 1.0)),
    ("payload", (0.2, 0.4, 0.9, 0.8)),
    ("ground", (0.6, 0.65, 0.6, 1.0)),
)
"""The bicycle's materials: name and RGBA [-]."""

_CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER
_CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
_BOX = mujoco.mjtGeom.mjGEOM_BOX
_TUBE_RADIUS_M = 0.015
_FLYWHEEL_THICKNESS_M = 0.03
_HORIZONTAL_AXLE_DEG = (90.0, 0.0, 0.0)  # a cylinder's axis (z) turned onto y
_LATERAL_AXLE_DEG = (0.0, 90.0, 0.0)  # a cylinder's axis (z) turned onto x


def parameters_text(values: dict[str, float]) -> str:
    """``name=value, ...`` with each value's shortest round-trip repr (for the model's comment)."""
    return ", ".join(f"{k}={v!r}" for k, v in values.items())


def bicycle_inertias(
    p: BikeParameters,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Principal moments [kg m^2] of the frame and of the flywheel, the first about x.

    The frame: I1 about the tilt axis (Table I); the other two are a sensible guess for a 1.19 m
    long frame (they do not enter the dynamics: both joints turn about x). The flywheel: I2 about
    its axis, a disc's diametral moments (3 cm thick) about the others.
    """
    i_long = p.m1 * GEOMETRY["length_m"] ** 2 / 12
    frame = (p.I1, i_long + 0.5 * p.I1, i_long)
    i_diam = p.I2 / 2 + p.m2 * _FLYWHEEL_THICKNESS_M**2 / 12
    return frame, (p.I2, i_diam, i_diam)


def add_materials(spec: mujoco.MjSpec, prefix: str = "") -> None:
    """The :data:`MATERIALS`, their names prefixed."""
    for name, rgba in MATERIALS:
        spec.add_material(name=prefix + name, rgba=rgba)


def new_bicycle_spec(
    model_name: str,
    p: BikeParameters,
    *,
    comment: str,
    contacts: bool,
    ground_size: tuple[float, float, float],
) -> tuple[mujoco.MjSpec, mujoco.MjsGeom]:
    """A spec with the document, the materials, the geom default and the world, no bicycle yet.

    Parameters
    ----------
    model_name : str
        The ``<mujoco model>`` name.
    p : BikeParameters
        Gravity ``g`` [m/s^2].
    comment : str
        The comment the saved MJCF starts with.
    contacts : bool
        Keep MuJoCo's contacts (on an elliptic friction cone); False disables them.
    ground_size : tuple of float
        The ground plane's half sizes and grid spacing [m].

    Returns
    -------
    spec, ground : the spec and its ``ground`` geom (for the kind's contact settings).
    """
    spec = mujoco.MjSpec()
    spec.modelname = model_name
    spec.comment = comment
    spec.compiler.degree = True
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    spec.compiler.savecompiled = False  # saved as written: Euler angles and fromto kept
    spec.compiler.savecanonical = False
    spec.option.timestep = TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = (0.0, 0.0, -p.g)
    disabled = int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    if contacts:
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    else:
        disabled |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    spec.option.disableflags = disabled
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    add_materials(spec)
    spec.default.geom.contype = 0
    spec.default.geom.conaffinity = 0
    spec.default.geom.group = 1
    world = spec.worldbody
    ground = world.add_geom(
        name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=ground_size, material="ground"
    )
    ground.group = 0
    sun = world.add_light(name="sun", pos=(0.0, -1.0, 3.0), dir=(0.0, 0.3, -1.0))
    sun.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    for name, pos, xyaxes in (
        ("side", (0.0, -2.6, 0.6), (1.0, 0.0, 0.0, 0.0, 0.2, 1.0)),
        ("rear", (-2.6, 0.0, 0.6), (0.0, -1.0, 0.0, 0.2, 0.0, 1.0)),
    ):
        camera = world.add_camera(name=name, pos=pos)
        camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
        camera.alt.xyaxes = xyaxes
    return spec, ground


def _geom(
    body: mujoco.MjsBody,
    name: str,
    kind: mujoco.mjtGeom,
    size: tuple[float, ...],
    material: str,
    *,
    pos: tuple[float, float, float] | None = None,
    euler: tuple[float, float, float] | None = None,
    fromto: tuple[float, ...] | None = None,
) -> mujoco.MjsGeom:
    """One visual geom (class default); ``size`` sets its leading entries only."""
    geom = body.add_geom(name=name, type=kind, material=material)
    for i, value in enumerate(size):
        geom.size[i] = value
    if pos is not None:
        geom.pos = pos
    if euler is not None:
        geom.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
        geom.alt.euler = euler
    if fromto is not None:
        geom.fromto = fromto
    return geom


def add_frame_geoms(
    frame: mujoco.MjsBody, p: BikeParameters, *, prefix: str = "", wheels: bool = True
) -> None:
    """The frame's visual geoms (mass-free, collision-free: class default).

    Parameters
    ----------
    frame : mujoco.MjsBody
        The frame body.
    p : BikeParameters
        The bicycle (the flywheel height h2 places the motor and the tubes).
    prefix : str
        Of the geoms' and materials' names.
    wheels : bool
        Include the two wheels and hubs drawn on the frame (the hinge model); the wheels model
        has them as bodies of their own.
    """
    geo = GEOMETRY
    length, height, width = geo["length_m"], geo["height_m"], geo["width_m"]
    rw = geo["wheel_radius_m"]
    rf = geo["flywheel_diameter_m"] / 2
    hub_x = length / 2 - rw  # wheel centres at +-hub_x, so the bike spans `length`
    h2 = p.h2
    top = height - 0.08  # top tube height
    bar_x, bar_z = hub_x - 0.12, height - _TUBE_RADIUS_M  # the handlebar's top: the height
    bracket = h2 - rf - 0.02  # the tubes meet below the flywheel

    def geom(name: str, kind: mujoco.mjtGeom, size: tuple, material: str, **at: tuple) -> None:
        _geom(frame, prefix + name, kind, size, prefix + material, **at)

    axle = _HORIZONTAL_AXLE_DEG
    if wheels:
        for side, x in (("rear", -hub_x), ("front", hub_x)):
            geom(f"{side}_wheel", _CYLINDER, (rw, 0.02), "tyre", pos=(x, 0, rw), euler=axle)
        for side, x in (("rear", -hub_x), ("front", hub_x)):
            geom(f"{side}_hub", _CYLINDER, (0.03, 0.03), "metal", pos=(x, 0, rw), euler=axle)
    tube = (_TUBE_RADIUS_M,)
    geom("chain_stay", _CAPSULE, tube, "paint", fromto=(-hub_x, 0, rw, 0, 0, bracket))
    geom("down_tube", _CAPSULE, tube, "paint", fromto=(0, 0, bracket, hub_x - 0.12, 0, top))
    geom("seat_tube", _CAPSULE, tube, "paint", fromto=(-0.2, 0, top, 0, 0, bracket))
    geom("seat_stay", _CAPSULE, tube, "paint", fromto=(-hub_x, 0, rw, -0.2, 0, top))
    geom("top_tube", _CAPSULE, tube, "paint", fromto=(-0.2, 0, top, hub_x - 0.12, 0, top))
    geom("fork", _CAPSULE, tube, "paint", fromto=(hub_x, 0, rw, bar_x, 0, bar_z))
    bar = (bar_x, -width / 2, bar_z, bar_x, width / 2, bar_z)
    geom("handlebar", _CAPSULE, tube, "metal", fromto=bar)
    geom("seat", _BOX, (0.09, 0.05, 0.015), "seat", pos=(-0.2, 0, top + 0.02))
    motor_at = (0.09, 0, h2)
    geom("motor_body", _CYLINDER, (0.035, 0.04), "motor", pos=motor_at, euler=_LATERAL_AXLE_DEG)
    mount = (0.01, 0.02, rf / 2 + 0.02)
    geom("flywheel_mount", _BOX, mount, "metal", pos=(-0.04, 0, h2 - rf / 2 - 0.02))
    geom("battery", _BOX, (0.08, 0.05, 0.03), "battery", pos=(-0.2, 0, top - 0.06))


def add_imu_site(frame: mujoco.MjsBody, prefix: str = "") -> mujoco.MjsSite:
    """The IMU (the MPU-6050) on the frame at its default height (:data:`GEOMETRY`)."""
    return frame.add_site(
        name=prefix + "imu",
        pos=(0.0, 0.0, GEOMETRY["imu_height_m"]),
        size=(0.015, 0.01, 0.004),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        rgba=(0.0, 0.6, 0.0, 1.0),
    )


def add_contact_marker(frame: mujoco.MjsBody, prefix: str = "") -> None:
    """The ``contact`` site at the frame's origin (a marker of the picture)."""
    site = frame.add_site(name=prefix + "contact")
    site.size[0] = 0.01  # the other two keep MuJoCo's default


def add_flywheel(
    frame: mujoco.MjsBody, p: BikeParameters, *, prefix: str = "", picture: bool = True
) -> mujoco.MjsBody:
    """The ``flywheel`` body: hinge ``flywheel`` about -x at height h2 on the frame, m2 on its
    axis, I2 about it, the bearing's viscous (``damping`` = b_v [N m s/rad]) and Coulomb
    (``frictionloss`` = tau_c [N m]) friction on the hinge when non-zero; its disc, hub and mark
    drawn when ``picture``."""
    flywheel = frame.add_body(name=prefix + "flywheel", pos=(0.0, 0.0, p.h2))
    joint = flywheel.add_joint(
        name=prefix + "flywheel", type=mujoco.mjtJoint.mjJNT_HINGE, axis=(-1, 0, 0)
    )
    if p.b_v > 0.0:
        joint.damping[0] = p.b_v
    if p.tau_c > 0.0:
        joint.frictionloss = p.tau_c
    _, moments = bicycle_inertias(p)
    set_inertial(flywheel, p.m2, (0.0, 0.0, 0.0), moments)
    if picture:
        rf = GEOMETRY["flywheel_diameter_m"] / 2
        axle = _LATERAL_AXLE_DEG
        disc, hub, mark = (
            prefix + "flywheel_disc",
            prefix + "flywheel_hub",
            prefix + "flywheel_mark",
        )
        _geom(flywheel, disc, _CYLINDER, (rf, 0.015), prefix + "flywheel", euler=axle)
        _geom(flywheel, hub, _CYLINDER, (0.025, 0.03), prefix + "metal", euler=axle)
        mark_size = (0.018, 0.012, 0.03)
        _geom(flywheel, mark, _BOX, mark_size, prefix + "mark", pos=(0, 0, rf - 0.035))
    return flywheel


def add_payload(frame: mujoco.MjsBody, prefix: str = "") -> None:
    """The massless ``payload`` body at the frame's origin: where the picture puts a load (its
    box in the hidden group 3). The simulation carries a load in the frame body itself."""
    payload = frame.add_body(name=prefix + "payload")
    size = (0.05, 0.05, 0.05)
    box = _geom(payload, prefix + "payload_box", _BOX, size, prefix + "payload")
    box.group = 3


def set_inertial(
    body: mujoco.MjsBody,
    mass: float,
    centre: tuple[float, float, float],
    moments: tuple[float, float, float],
) -> None:
    """An explicit inertial: ``mass`` [kg] at ``centre`` [m], principal ``moments`` [kg m^2]
    along the body's axes."""
    body.explicitinertial = True
    body.mass = mass
    body.ipos = centre
    body.inertia = moments


def add_motor(spec: mujoco.MjSpec, p: BikeParameters, prefix: str = "") -> mujoco.MjsActuator:
    """MuJoCo's DC motor ``motor`` on the flywheel joint, driven by its terminal voltage [V].

    Gear a, ``motorconst = (Km, Ke)``, ``resistance = R``, ``ctrlrange`` +-:data:`SUPPLY_V`. No
    inductance: Table I gives none and eq. (5) has no current state, so the current is
    algebraic, i = (U - a K phi_dot) / R, and the actuator force (the torque before the gear) is
    K i with K = sqrt(Km Ke). A winding of a tenth of a millihenry would add an electrical pole
    near R/L, far above the loop's bandwidth and its sampling rate.
    """
    motor = spec.add_actuator(name=prefix + "motor", target=prefix + "flywheel")
    motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
    motor.set_to_dcmotor(motorconst=(p.Km, p.Ke), resistance=p.R)
    motor.gear[0] = p.a
    motor.ctrlrange = (-SUPPLY_V, SUPPLY_V)
    return motor


def add_sensor(
    spec: mujoco.MjSpec, name: str, kind: mujoco.mjtSensor, objtype: mujoco.mjtObj, objname: str
) -> None:
    """One sensor ``name`` of ``kind`` on the object ``objname`` of ``objtype``."""
    spec.add_sensor(name=name, type=kind, objtype=objtype, objname=objname)


def set_supply(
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


def body_id(model: mujoco.MjModel, name: str) -> int | None:
    """The id of a body, or None when the model has none of that name."""
    found = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    return int(found) if found >= 0 else None
