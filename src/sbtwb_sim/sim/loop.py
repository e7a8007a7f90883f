"""The fixed-rate control loop: bicycles in MuJoCo under a discretised controller.

One implementation, a batched kernel: N independent bicycles (one MjModel, no contact between
them, per-bicycle parameters, supplies, current limits, disturbances, sensors and seeds) advance in
one ``mj_step`` per loop period, and their controllers (the same discretised controller, one state
each) update as one array operation (:class:`~sbtwb_sim.sim.discrete.BatchController`).
:func:`simulate` is a batch of one; :func:`simulate_batch` groups its configs by what one model
must share (the model kind, the loop rate, the physics step, the discretisation and gravity) and
runs each group through the kernel. The model is built by a model kind
(:data:`sbtwb_sim.sim.model.MODEL_KINDS`), which also gives the one read-out of the state.

A bicycle's run is bit for bit the same in a batch of any size (so in ``sbtwb run`` and in a
campaign batch of 1,000): the bicycles are independent trees of one model, the controllers'
update sums each row in the same order whatever N is (``numpy.einsum``), and the sensors
(:class:`~sbtwb_sim.sim.sensors.ImuBank`, :class:`~sbtwb_sim.sim.sensors.EncoderBank`) are
elementwise. The model leaves out what only the picture needs (recordings draw the kind's
picture model) and computes MuJoCo's sensors only on the last physics sub-step of a period, the
one the IMU reads.

One loop sample k (time ``t_k = k T``, ``T = 1 / loop_rate_hz``), for every bicycle still running:

1. read the true state at ``t_k`` (``qpos``/``qvel``); a non-finite theta ends that run
   (``diverged``);
2. measure: the true state (ideal sensor) or the IMU (MuJoCo's accelerometer and gyro, as
   evaluated at the start of the last physics sub-step, i.e. half a millisecond old with the
   defaults, plus noise, bias and quantisation, fused by the complementary filter) and the
   encoder's online speed estimate; the controller's inputs are the signals its
   ``input_labels`` name (``scenarios/README.md``);
3. the voltage bounds of this sample: ``+-supply_v`` intersected with the driver's current
   window ``[a K phi_dot - R I_max, a K phi_dot + R I_max]`` (:func:`voltage_bounds`);
4. the controller: ``u_k`` and the state update with anti-windup inside
   (:mod:`sbtwb_sim.sim.discrete`); a non-finite ``u_k`` ends the run (``diverged``);
5. the applied voltage is ``u_k`` or, with ``delay_samples = 1``, ``u_{k-1}`` (0 at k = 0),
   clipped to this sample's bounds; it stays on for the whole period (zero-order hold, MuJoCo's
   ``ctrl``). A voltage MuJoCo calls bad (|U| > ``mjMAXVAL`` = 1e10 V, or non-finite) ends that
   run as ``diverged`` (mjWARN_BADCTRL) before MuJoCo sees it: MuJoCo would zero the controls
   of every bicycle of the model;
6. disturbances: the lateral force of every active push and wind as ``xfrc_applied`` on the frame
   (force along +y at the given height on the frame, expressed at the frame's centre of mass as
   the force plus the couple ``(h - h1) up x F``, updated with theta each sample); a payload
   change sets the frame body's inertial to the frame and its payloads as one rigid body
   (``body_mass``/``body_ipos``/``body_inertia``/``body_iquat``,
   :func:`~sbtwb_sim.sim.model.frame_inertial`; ``h1`` stays the frame's own);
7. record; ``|theta| > fall_limit_deg`` ends the run (``fell``); after a run's last sample (or its
   end) its bicycle is put at rest upright with zero voltage and no force, so it changes nothing
   any more; if any run goes on, ``T / physics_dt_s`` MuJoCo steps, and a check of MuJoCo's
   warnings ``mjWARN_BADQACC`` and ``mjWARN_BADCTRL``, attributed to a bicycle by the warning's
   index (``diverged``; the others, BADQPOS and BADQVEL, leave a non-finite state that step 1
   catches, and all four are checked again at the end). MuJoCo's auto-reset is disabled, so
   nothing is reset behind the loop's back.

Summary figures: ``max_abs_voltage_v`` is the largest applied |U|; ``saturated_fraction`` the
share of samples whose held command the bounds changed; ``physics_steps`` the MuJoCo steps taken
for that bicycle while its run went on (none after its last sample).

Timing of disturbances: everything switches at loop samples. A push acts on the samples
``t_k`` in ``[time_s, time_s + duration_s)`` rounded to whole periods (at least one); its force is
scaled by ``duration_s / (n T)`` so that the impulse is exactly ``force_n * duration_s``. Loads go
on at the first sample at or after ``add_s`` and off at the first one at or after ``remove_s``.

Derived records, computed after the loop from the recorded samples (they do not feed back):
the motor current ``i_k = (U_k - a K phi_dot_k) / R`` (MuJoCo's dcmotor without inductance, K =
sqrt(Km Ke); a test checks it equals MuJoCo's actuator force / K), the energy drawn from the
supply ``sum_k U_k (U_k - a K (phi_dot_k + phi_dot_{k+1}) / 2) / R T`` (trapezoidal in the current
over each held period), the body poses (MuJoCo's kinematics of the run's own model at each
recorded state, the payload's from the frame's), the disturbance moment about the contact line.
Outcomes and the settling time:
:mod:`sbtwb_sim.sim.outcome`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control
import mujoco
import numpy as np

from ..controllers import SIGNALS
from ..errors import InputError
from ..plant import BikeParameters, bike_or_default
from .config import LoadChange, SimConfig, loop_timing
from .discrete import (
    BatchController,
    ControllerImplementation,
    SingleAdapter,
    discretize,
)
from .model import ModelIndex, frame_inertial, model_kind, motor_constant, strided
from .outcome import classify, drift, settling_time
from .result import Event, RunResult
from .sensors import ComplementaryImu, EncoderBank, ImuBank, encoder_counts, encoder_speed

__all__ = ["SimulationInterrupted", "simulate", "simulate_batch", "voltage_bounds"]

_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS", "mjWARN_BADCTRL")
_EPS_T = 1e-9
_MAXVAL_SQ = mujoco.mjMAXVAL**2  # a |ctrl| beyond mjMAXVAL is "bad" to MuJoCo


class SimulationInterrupted(Exception):
    """Ctrl-C during a simulation; ``partial`` holds the (first) run up to the interruption.

    Attributes
    ----------
    partial : RunResult
        Every sample completed before the interruption, judged by the same rules
        (``interrupted`` is True).
    partials : list of RunResult
        The same for every run of the batch (in order; for :func:`simulate` just ``[partial]``).
    """

    def __init__(self, partial: RunResult, partials: list[RunResult] | None = None) -> None:
        t_end = float(partial.time_s[-1]) if partial.time_s.size else 0.0
        super().__init__(f"simulation interrupted at t = {t_end:.3f} s")
        self.partial = partial
        self.partials = partials if partials is not None else [partial]


def _sample_at(t: float, period: float) -> int:
    """The first sample index whose time is at or after t."""
    return max(0, math.ceil(t / period - _EPS_T))


@dataclass
class _Schedule:
    """Disturbances per sample, precomputed."""

    active: list[bool]  # any lateral force at sample k
    force: np.ndarray  # total lateral force [N]
    moment: np.ndarray  # sum of force x height [N m] (moment about the contact line when upright)
    payload: dict[int, tuple[float, tuple[float, float, float], tuple[float, float, float]]]
    load_mass: np.ndarray  # payload mass [kg] at sample k
    load_offset: np.ndarray  # payload mass x lateral offset [kg m] at sample k
    events: list[Event]


def _payload(
    active: list[LoadChange],
) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
    """Combined point masses: (mass, centre (x, y, z) in the frame, diagonal inertia about it)."""
    mass = sum(ld.mass_kg for ld in active)
    if mass == 0.0:
        return 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    y = sum(ld.mass_kg * ld.offset_m for ld in active) / mass
    z = sum(ld.mass_kg * ld.height_m for ld in active) / mass
    iyy = sum(ld.mass_kg * (ld.height_m - z) ** 2 for ld in active)
    izz = sum(ld.mass_kg * (ld.offset_m - y) ** 2 for ld in active)
    # About x (the only axis the frame turns about) the combined inertia is exact.
    return mass, (0.0, y, z), (iyy + izz, iyy, izz)


def _schedule(config: SimConfig, period: float, n: int) -> _Schedule:
    force = np.zeros(n)
    moment = np.zeros(n)
    events: list[Event] = []
    for p in config.pushes:
        k0 = _sample_at(p.time_s, period)
        count = max(1, round(p.duration_s / period))
        f = p.force_n * p.duration_s / (count * period)
        force[k0 : k0 + count] += f
        moment[k0 : k0 + count] += f * p.height_m
        events.append(
            Event(
                k0 * period,
                "push",
                f"push of {p.force_n:g} N for {p.duration_s:g} s at {p.height_m:g} m "
                f"(impulse {p.force_n * p.duration_s:g} N s)",
                {
                    "force_n": p.force_n,
                    "duration_s": p.duration_s,
                    "height_m": p.height_m,
                    "impulse_n_s": p.force_n * p.duration_s,
                },
            )
        )
    for w in config.winds:
        k0, k1 = _sample_at(w.start_s, period), _sample_at(w.stop_s, period)
        force[k0:k1] += w.force_n
        moment[k0:k1] += w.force_n * w.height_m
        data = {"force_n": w.force_n, "height_m": w.height_m}
        events.append(
            Event(k0 * period, "wind_on", f"side wind {w.force_n:g} N at {w.height_m:g} m", data)
        )
        events.append(Event(k1 * period, "wind_off", "side wind stops", data))
    changes: dict[int, list[tuple[bool, LoadChange]]] = {}
    for ld in config.loads:
        changes.setdefault(_sample_at(ld.add_s, period), []).append((True, ld))
        if ld.remove_s is not None:
            changes.setdefault(_sample_at(ld.remove_s, period), []).append((False, ld))
    payload = {}
    load_mass = np.zeros(n)
    load_offset = np.zeros(n)
    active: list[LoadChange] = []
    for k in sorted(changes):
        for on, ld in changes[k]:
            data = {"mass_kg": ld.mass_kg, "height_m": ld.height_m, "offset_m": ld.offset_m}
            if on:
                active.append(ld)
                events.append(
                    Event(
                        k * period,
                        "load_on",
                        f"payload {ld.mass_kg:g} kg at {ld.height_m:g} m, offset {ld.offset_m:g} m",
                        data,
                    )
                )
            else:
                active.remove(ld)
                events.append(
                    Event(k * period, "load_off", f"payload {ld.mass_kg:g} kg removed", data)
                )
        payload[k] = _payload(active)
        mass = payload[k][0]
        load_mass[k:] = mass
        load_offset[k:] = mass * payload[k][1][1]
    return _Schedule(
        (force != 0.0).tolist(), force, moment, payload, load_mass, load_offset, events
    )


def voltage_bounds(
    supply_v: float | None, current_limit_a: float | None, back_emf_v: float, R: float
) -> tuple[float, float]:
    """The voltage a driver can apply at this instant [V]: ``(lo, hi)``.

    The supply ``[-supply_v, supply_v]`` (unbounded when None), intersected, with a current
    limit I_max, with ``[e_b - R I_max, e_b + R I_max]`` around the present back-EMF
    ``e_b = a K phi_dot``, so that ``|i| = |U - e_b| / R <= I_max``. When the two do not meet
    (``|e_b| > supply_v + R I_max``: the flywheel spins faster than the supply can hold), the
    supply bound nearest the window is applied and the current exceeds the limit.
    """
    vmax = math.inf if supply_v is None else float(supply_v)
    if current_limit_a is None:
        return -vmax, vmax
    width = R * current_limit_a
    lo, hi = max(-vmax, back_emf_v - width), min(vmax, back_emf_v + width)
    if lo > hi:
        lo = hi = vmax if back_emf_v > 0 else -vmax
    return lo, hi


def simulate(
    config: SimConfig,
    controller: control.StateSpace | None,
    *,
    name: str,
    params: BikeParameters | None = None,
    progress: Callable[[float], None] | None = None,
    implementation: ControllerImplementation | None = None,
) -> RunResult:
    """Run one controller in one experiment: a batch of one through the kernel.

    Parameters
    ----------
    config : SimConfig
        The experiment (initial tilt, loop, supply, anti-windup, sensors, disturbances, outcome
        rules).
    controller : control.StateSpace or None
        Continuous-time controller from its measured signals (``input_labels``, see
        :data:`sbtwb_sim.controllers.SIGNALS`; one unnamed input is the tilt error e [rad]) to
        the voltage U [V], e.g. from :func:`sbtwb_sim.controllers.load`; discretised here at
        ``config.loop_rate_hz`` and run with ``config.anti_windup``. May be None when
        ``implementation`` is given.
    name : str
        The controller's name, for the result.
    params : BikeParameters, optional
        The bicycle (Table I by default); the driver's current limit is ``config.loop``'s.
    progress : callable, optional
        Called with the fraction done (0..1) about a hundred times per run.
    implementation : ControllerImplementation, optional
        Replaces the library's own discretised controller (the protocol of
        :mod:`sbtwb_sim.sim.discrete`); it is reset before the run.

    Returns
    -------
    RunResult
        Every sample from t = 0 to the end (or the fall); see :mod:`sbtwb_sim.sim.result`.

    Raises
    ------
    InputError
        A controller the loop cannot run (the key and the value are named).
    SimulationInterrupted
        On KeyboardInterrupt; ``.partial`` holds the run so far.
    """
    if implementation is None and controller is None:
        raise InputError("needs a controller or an implementation", key="controller")
    bike = bike_or_default(params)
    return _kernel([config], controller, name, [bike], progress, implementation)[0]


def simulate_batch(
    configs: Sequence[SimConfig],
    controller: control.StateSpace,
    *,
    name: str,
    params: Sequence[BikeParameters] | None = None,
    progress: Callable[[float], None] | None = None,
    poses: bool = True,
) -> list[RunResult]:
    """Run one controller on many bicycles through the batched kernel (interface 3).

    Parameters
    ----------
    configs : sequence of SimConfig
        One experiment per bicycle (any mix of durations, tilts, supplies, anti-windup schemes,
        delays, sensors, seeds and disturbances).
    controller : control.StateSpace
        The continuous-time controller, as for :func:`simulate` (one for the whole batch).
    name : str
        The controller's name, for every result.
    params : sequence of BikeParameters, optional
        One bicycle per config (Table I for all by default): masses, inertias, heights, motor
        constants, current limits.
    progress : callable, optional
        Called with the fraction of the batch done (0..1).
    poses : bool
        Compute the body poses (``body_pos_m``, ``body_quat_wxyz``, for recordings); False
        leaves them empty (zero bodies), which a campaign does not need.

    Returns
    -------
    list of RunResult
        One per config, in order. Each equals the single run of :func:`simulate` bit for bit:
        the bicycles are independent trees of one model, and every bicycle's arithmetic
        (controller, sensors) is elementwise or summed in the same order for any batch size.

    Notes
    -----
    Configs that differ in the model kind, the loop rate, the physics step, the discretisation
    or gravity cannot share a model: they run as separate groups, one kernel call each. Each
    result's ``wall_s`` is its share of its group's loop time (the group's time / its size). Ctrl-C
    raises :class:`SimulationInterrupted` whose ``partials`` hold every run of the group in
    progress.
    """
    configs = list(configs)
    bikes = list(params) if params is not None else [BikeParameters()] * len(configs)
    if len(bikes) != len(configs):
        raise InputError(
            f"needs one BikeParameters per config ({len(configs)})",
            key="params",
            value=len(bikes),
        )
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, (cfg, bike) in enumerate(zip(configs, bikes, strict=True)):
        key = (cfg.model, cfg.loop_rate_hz, cfg.physics_dt_s, cfg.discretization, bike.g)
        groups.setdefault(key, []).append(i)
    out: list[RunResult | None] = [None] * len(configs)
    total = max(1, len(configs))
    done = 0
    for members in groups.values():

        def report(fraction: float, start: int = done, size: int = len(members)) -> None:
            if progress is not None:
                progress((start + fraction * size) / total)

        results = _kernel(
            [configs[i] for i in members],
            controller,
            name,
            [bikes[i] for i in members],
            report if progress is not None else None,
            None,
            poses,
        )
        for i, result in zip(members, results, strict=True):
            out[i] = result
        done += len(members)
    return [r for r in out if r is not None]


@dataclass
class _Bike:
    """One bicycle of a batch: its experiment, parameters and per-run state."""

    config: SimConfig
    params: BikeParameters
    index: ModelIndex
    n: int
    sched: _Schedule
    sensor: ComplementaryImu | None
    count: int = 0
    steps: int = 0
    fell: bool = False
    diverged: bool = False
    reason: str = ""


def _kernel(
    configs: list[SimConfig],
    controller: control.StateSpace | None,
    name: str,
    params: list[BikeParameters],
    progress: Callable[[float], None] | None,
    implementation: ControllerImplementation | None,
    record_poses: bool = True,
) -> list[RunResult]:
    """The loop (module docstring) for bicycles that share a model (the group of a batch)."""
    first = configs[0]
    period, sub, _ = loop_timing(first)
    N = len(configs)
    if implementation is not None:
        if N != 1:
            raise InputError("an implementation runs one bicycle", key="implementation")
        ctl: BatchController | SingleAdapter = SingleAdapter(implementation)
    else:
        dc = discretize(controller, first.loop_rate_hz, first.discretization)
        ctl = BatchController(dc, [c.anti_windup for c in configs])
    ctl.reset()
    inputs = tuple(ctl.inputs)
    for signal in inputs:
        if signal not in SIGNALS:
            raise InputError(
                f"unknown signal (known: {', '.join(SIGNALS)})", key="inputs", value=signal
            )
    kind = model_kind(first.model)
    model, indices = kind.build(params, [c.supply_v for c in configs], configs)
    model.opt.timestep = first.physics_dt_s
    data = mujoco.MjData(model)
    bikes = []
    for cfg, bike, ix in zip(configs, params, indices, strict=True):
        model.site_pos[ix.imu_site] = (0.0, 0.0, float(cfg.sensor.imu_height_m))
        n = loop_timing(cfg)[2]
        imu = cfg.sensor.model == "imu"
        sensor = ComplementaryImu(cfg.sensor, period, n, cfg.seed) if imu else None
        bikes.append(_Bike(cfg, bike, ix, n, _schedule(cfg, period, n), sensor))
    # The IMUs (and, for a wheel_speed input, the encoders) of the bicycles that have them, one
    # array operation per sample: IR are their rows.
    IR = np.array([i for i, b in enumerate(bikes) if b.sensor is not None], dtype=np.intp)
    any_imu = IR.size > 0
    imu_all = IR.size == len(bikes)  # every bicycle has one: the IMUs' rows are all rows
    imus = ImuBank([bikes[i].sensor for i in IR])  # type: ignore[misc]
    encoders = (
        EncoderBank([bikes[i].config.sensor.encoder_ppr for i in IR], period)
        if "wheel_speed" in inputs
        else None
    )
    kind.start(model, data, indices, configs)  # at rest, tilted by theta0 (the model kind's way)
    # Only the IMU reads MuJoCo's sensors, and only those the last physics step of a period
    # computed; they never feed the dynamics. So without an IMU they stay off, and with one they
    # are off for the first sub - 1 steps of each period (the same readings, about 15 % faster).
    sensors_off = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    sensors_on = int(model.opt.disableflags)
    split_step = sub > 1 and any_imu
    if not any_imu:
        model.opt.disableflags = sensors_off
    mujoco.mj_forward(model, data)
    nmax = max(b.n for b in bikes)
    _, _, WQ, WD = kind.state_addresses(indices)
    read_tilt = kind.reader(indices)  # (qpos, qvel) -> (theta, theta_dot) of every bicycle
    MI = np.array([ix.motor for ix in indices], dtype=np.intp)
    FB = np.array([ix.frame for ix in indices], dtype=np.intp)
    # The frames' own inertials: a payload is carried by its frame (one rigid body).
    frame0 = [
        (
            float(model.body_mass[f]),
            model.body_ipos[f].copy(),
            model.body_inertia[f].copy(),
            model.body_iquat[f].copy(),
        )
        for f in FB
    ]
    GX = np.array([ix.gyro for ix in indices], dtype=np.intp)
    AY = np.array([ix.accel + 1 for ix in indices], dtype=np.intp)
    AZ = AY + 1
    qpos_owner = np.full(model.nq, -1)
    dof_owner = np.full(model.nv, -1)
    roots = model.body_rootid
    for i, ix in enumerate(indices):  # every joint of the bicycle's tree
        for j in np.flatnonzero(roots[model.jnt_bodyid] == ix.frame):
            q0, d0 = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
            size = {0: 7, 1: 4}.get(int(model.jnt_type[j]), 1)  # free, ball, hinge/slide
            qpos_owner[q0 : q0 + size] = i
            dof_owner[d0 : d0 + {0: 6, 1: 3}.get(int(model.jnt_type[j]), 1)] = i
    act_owner = {int(m): i for i, m in enumerate(MI)}

    vmax = np.array([math.inf if c.supply_v is None else float(c.supply_v) for c in configs])
    limited = np.array([c.loop.current_limit_a is not None for c in configs])
    any_limit = bool(limited.any())
    emf = np.array([b.a * motor_constant(b) for b in params])
    width = np.array(
        [
            b.R * c.loop.current_limit_a if c.loop.current_limit_a else math.inf
            for b, c in zip(params, configs, strict=True)
        ]
    )
    delay = np.array([c.delay_samples == 1 for c in configs])
    any_delay = bool(delay.any())
    fall = np.array([math.radians(c.fall_limit_deg) for c in configs])
    h1 = model.body_ipos[FB, 2].copy()  # the frame body's centre of mass (h1 on the hinge)
    last = np.array([b.n - 1 for b in bikes])
    # Hot addresses as slices where they are evenly spaced (views, faster than gathers).
    GXI, AYI, AZI = strided(GX[IR]), strided(AY[IR]), strided(AZ[IR])
    MIs, FBs, IRs = strided(MI), strided(FB), strided(IR)
    WQs, WDs = strided(WQ), strided(WD)
    simple = inputs == ("tilt_error",)
    force = np.zeros((nmax, N))
    moment = np.zeros((nmax, N))
    for i, b in enumerate(bikes):  # only the samples with a force (a push is a few of them)
        pushed = np.flatnonzero((b.sched.force != 0.0) | (b.sched.moment != 0.0))
        force[pushed, i] = b.sched.force[pushed]
        moment[pushed, i] = b.sched.moment[pushed]
    any_force = np.any(force != 0.0, axis=1).tolist()
    payload_at: dict[int, list[tuple[int, tuple]]] = {}
    for i, b in enumerate(bikes):
        for k, value in b.sched.payload.items():
            payload_at.setdefault(k, []).append((i, value))

    # Records: one column per bicycle (theta and theta_dot as the loop read them), and the whole
    # model's qpos only for the body poses of recordings.
    qpos_log = np.zeros((nmax if record_poses else 0, model.nq))
    tilt_log = np.zeros((nmax, N))
    rate_log = np.zeros((nmax, N))
    phi_log = np.zeros((nmax, N))
    phid_log = np.zeros((nmax, N))
    cmd_log = np.zeros((nmax, N))
    meas_log = np.zeros((nmax, N))
    applied_log = np.zeros((nmax, N))
    clipped_log = np.zeros((nmax, N), dtype=bool)

    qpos, qvel, ctrl, xfrc, sd = data.qpos, data.qvel, data.ctrl, data.xfrc_applied, data.sensordata
    body_mass, body_ipos, body_inertia, body_iquat = (
        model.body_mass, model.body_ipos, model.body_inertia, model.body_iquat
    )  # fmt: skip
    warns = [data.warning[int(getattr(mujoco.mjtWarning, w))] for w in _WARNINGS]
    bad_qacc, bad_ctrl = warns[0], warns[3]
    seen_qacc = seen_ctrl = 0  # warning counts already attributed
    running = np.ones(N, dtype=bool)
    all_running = True
    fall_min = float(np.min(fall))
    fall_sq = fall_min**2  # sum theta^2 below this: nobody fell
    next_end = int(np.min(last))
    lo = -vmax
    hi = vmax.copy()
    u_prev = np.zeros(N)
    Y = np.zeros((N, len(inputs)))
    was_force = False
    every = max(1, (nmax - 1) // 100)
    next_report = every if progress is not None else nmax + 1
    step = mujoco.mj_step
    messages: list[str] = []  # MuJoCo's warnings, caught instead of written to MUJOCO_LOG.TXT
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)

    def finish(rows: np.ndarray, count: int, steps: int) -> None:
        """End these runs (``count`` samples recorded, ``steps`` periods stepped); put their
        bicycles at rest upright, unpowered, unpushed."""
        nonlocal all_running, next_end
        for i in np.flatnonzero(rows & running):
            bikes[i].count, bikes[i].steps = count, steps
        running[rows] = False
        all_running = False
        kind.park(model, data, indices, rows)
        ctrl[MI[rows]] = 0.0
        xfrc[FB[rows]] = 0.0
        ctl.reset_rows(rows)
        if running.any():
            next_end = int(np.min(last[running]))

    def diverge(rows: np.ndarray, reason: str) -> None:
        for i in np.flatnonzero(rows & running):
            bikes[i].diverged, bikes[i].reason = True, reason

    t_wall = time.perf_counter()
    recorded = 0  # samples recorded for the runs still going
    try:
        for k in range(nmax):
            th, th_rate = read_tilt(qpos, qvel)
            tt = th.dot(th)  # below fall_sq: nobody fell; finite: every theta is finite
            if not tt < math.inf:  # a non-finite theta somewhere (or a huge one)
                bad = running & ~np.isfinite(th)
                if bad.any():
                    diverge(bad, "non-finite tilt")
                    finish(bad, k, k)
                    if not running.any():
                        break
                    th, th_rate = read_tilt(qpos, qvel)
                    tt = th.dot(th)
            thm = th
            if any_imu:
                est = imus.measure(k, sd[GXI], sd[AYI], sd[AZI])
                if imu_all:
                    thm = est if all_running else np.where(running, est, th)
                else:
                    thm = th.copy()
                    thm[IRs] = est if all_running else np.where(running[IRs], est, th[IRs])
            if any_limit:
                eb = emf * qvel[WD]
                lo = np.maximum(-vmax, eb - width)
                hi = np.minimum(vmax, eb + width)
                empty = lo > hi
                if empty.any():
                    edge = np.where(eb > 0, vmax, -vmax)
                    lo = np.where(empty, edge, lo)
                    hi = np.where(empty, edge, hi)
            if simple:
                Y[:, 0] = -thm
            else:
                _measurements(Y, inputs, thm, th_rate, k, IRs, imus, encoders, qpos, qvel, WQ, WD)
            u, ua = ctl.step(Y, lo, hi)
            uu = u.dot(u)
            if uu - uu != 0.0:  # inf or nan somewhere (or a huge finite u: checked here)
                bad = running & ~np.isfinite(u)
                if bad.any():
                    diverge(bad, "non-finite controller output")
                    finish(bad, k, k)
                    if not running.any():
                        break
                    u = np.where(running, u, 0.0)
                    ua = np.where(running, ua, 0.0)
            if any_delay:
                held = np.where(delay, u_prev, u)
                u_prev = u
                applied = np.minimum(np.maximum(held, lo), hi)
            else:
                held = u
                applied = ua
            if not all_running:
                applied = np.where(running, applied, 0.0)
            bad_ctrl_rows = None
            aa = applied.dot(applied)
            if not aa <= _MAXVAL_SQ:  # MuJoCo would flag it and zero every bicycle's ctrl
                bad_ctrl_rows = running & ~(np.abs(applied) <= mujoco.mjMAXVAL)
                ctrl[MIs] = np.where(bad_ctrl_rows, 0.0, applied)
            else:
                ctrl[MIs] = applied
            if any_force[k]:
                f, mk = force[k], moment[k]
                if not all_running:  # a finished run's bicycle stays unpushed (exactly +0.0)
                    f, mk = np.where(running, f, 0.0), np.where(running, mk, 0.0)
                xfrc[FBs, 1] = f
                xfrc[FBs, 3] = (f * h1 - mk) * np.cos(th)
                was_force = True
            elif was_force:
                xfrc[FBs, 1] = 0.0
                xfrc[FBs, 3] = 0.0
                was_force = False
            if k in payload_at:
                for i, load in payload_at[k]:
                    fb = FB[i]
                    body_mass[fb], body_ipos[fb], body_inertia[fb], body_iquat[fb] = frame_inertial(
                        frame0[i], load
                    )
            if record_poses:
                qpos_log[k] = qpos
            tilt_log[k] = th
            rate_log[k] = th_rate
            phi_log[k] = qpos[WQs]
            phid_log[k] = qvel[WDs]
            cmd_log[k] = u
            meas_log[k] = thm
            applied_log[k] = applied
            clipped_log[k] = applied != held
            if not tt < fall_sq:
                abs_th = np.abs(th)
                if abs_th.max() > fall_min:
                    over = running & ~(abs_th <= fall)
                    if over.any():
                        for i in np.flatnonzero(over):
                            bikes[i].fell = True
                        finish(over, k + 1, k)
            if bad_ctrl_rows is not None and bad_ctrl_rows.any():
                diverge(bad_ctrl_rows, "MuJoCo warning mjWARN_BADCTRL (control beyond 1e10)")
                finish(bad_ctrl_rows, k + 1, k + 1)
            if k == next_end:
                finish(running & (last == k), k + 1, k)
            recorded = k + 1
            if not all_running and not running.any():
                break
            if split_step:
                model.opt.disableflags = sensors_off
                step(model, data, sub - 1)
                model.opt.disableflags = sensors_on
                step(model, data, 1)
            else:
                step(model, data, sub)
            if bad_qacc.number > seen_qacc or bad_ctrl.number > seen_ctrl:
                # MuJoCo zeroes a bad ctrl and flags a bad acceleration: that run cannot go on
                for w, owner, label in (
                    (bad_qacc, dof_owner, "mjWARN_BADQACC"),
                    (bad_ctrl, None, "mjWARN_BADCTRL"),
                ):
                    seen = seen_qacc if owner is not None else seen_ctrl
                    if w.number <= seen:
                        continue
                    info = int(w.lastinfo)
                    who = act_owner.get(info, -1) if owner is None else _owner(owner, info)
                    rows = np.zeros(N, dtype=bool)
                    if 0 <= who < N and running[who]:
                        rows[who] = True
                    else:  # not attributable: every run still going is suspect
                        rows = running.copy()
                    diverge(rows, f"MuJoCo warning {label}")
                    finish(rows, k + 1, k + 1)
                seen_qacc, seen_ctrl = bad_qacc.number, bad_ctrl.number
                if not running.any():
                    break
            if k >= next_report:
                progress(k / (nmax - 1))  # type: ignore[misc]
                next_report += every
    except KeyboardInterrupt:
        wall = time.perf_counter() - t_wall
        mujoco.set_mju_user_warning(previous_handler)
        for i in np.flatnonzero(running):  # the runs still going: what they recorded so far
            bikes[i].count, bikes[i].steps = recorded, max(recorded - 1, 0)
        logs = _split_logs(
            tilt_log, rate_log, phi_log, phid_log, cmd_log, meas_log, applied_log, clipped_log
        )
        poses = _poses(model, indices, bikes, qpos_log, record_poses)
        partials = [
            _result(
                b,
                i,
                logs,
                poses,
                name,
                ctl.order,
                period,
                sub,
                wall,
                True,
            )
            for i, b in enumerate(bikes)
        ]
        raise SimulationInterrupted(partials[0], partials) from None
    finally:
        mujoco.set_mju_user_warning(previous_handler)
    wall = time.perf_counter() - t_wall
    for w, label, owner in zip(
        warns, _WARNINGS, (dof_owner, dof_owner, qpos_owner, None), strict=True
    ):
        if w.number:
            info = int(w.lastinfo)
            who = act_owner.get(info, -1) if owner is None else _owner(owner, info)
            targets = [bikes[who]] if 0 <= who < N else bikes
            for b in targets:
                if not b.diverged and not b.fell:
                    b.diverged, b.reason = True, f"MuJoCo warning {label}"
    if messages:
        for b in bikes:
            if b.diverged:
                b.reason += f" ({messages[0].strip()})"
    if progress is not None:
        progress(1.0)
    logs = _split_logs(
        tilt_log, rate_log, phi_log, phid_log, cmd_log, meas_log, applied_log, clipped_log
    )
    poses = _poses(model, indices, bikes, qpos_log, record_poses)
    return [
        _result(b, i, logs, poses, name, ctl.order, period, sub, wall / N)
        for i, b in enumerate(bikes)
    ]


def _owner(owner: np.ndarray, info: int) -> int:
    """The bicycle that owns a qpos or dof address named by a MuJoCo warning (-1: none)."""
    return int(owner[info]) if 0 <= info < owner.size else -1


def _split_logs(*columns: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-bicycle rows (N, samples) of the records (samples, N): theta, theta_dot, phi, phi_dot,
    command, measured tilt, applied voltage, clipped. Transposed once, so that each run's records
    are contiguous; in blocks of 256 samples, which keeps the strided reads in cache (about four
    times faster than one transposing copy of the whole record)."""
    out = []
    for a in columns:
        t = np.empty(a.shape[::-1], dtype=a.dtype)
        for k in range(0, a.shape[0], 256):
            t[:, k : k + 256] = a[k : k + 256].T
        out.append(t)
    return tuple(out)


def _measurements(
    Y: np.ndarray,
    inputs: tuple[str, ...],
    thm: np.ndarray,
    th_rate: np.ndarray,
    k: int,
    IR: np.ndarray | slice,
    imus: ImuBank,
    encoders: EncoderBank | None,
    qpos: np.ndarray,
    qvel: np.ndarray,
    WQ: np.ndarray,
    WD: np.ndarray,
) -> None:
    """Fill Y with the controller's measured signals (``scenarios/README.md``, [sensor]).

    ``tilt_rate`` is the true theta_dot with the ideal sensor, the gyro reading (noise, bias,
    quantisation, as the filter saw it) with the IMU; ``wheel_speed`` the true phi_dot with the
    ideal sensor, the encoder's online estimate with the IMU (rows ``IR``). The rows of finished
    runs get values too; nothing reads them.
    """
    for j, signal in enumerate(inputs):
        if signal == "tilt_error":
            Y[:, j] = -thm
        elif signal == "tilt":
            Y[:, j] = thm
        elif signal == "tilt_rate":
            Y[:, j] = th_rate
            Y[IR, j] = imus.rate
        else:  # wheel_speed
            Y[:, j] = qvel[WD]
            if encoders is not None:
                Y[IR, j] = encoders.measure(k, qpos[WQ[IR]])


def _poses(
    model: mujoco.MjModel,
    indices: list[ModelIndex],
    bikes: list[_Bike],
    qpos_log: np.ndarray,
    enabled: bool,
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Body names and world poses of every bicycle at every recorded sample.

    MuJoCo's kinematics of the batch's own model at each recorded ``qpos``, plus the
    ``payload`` (last), which rides on the frame: at the frame's pose moved by the payload's
    centre in the frame as scheduled (the frame's origin while there is none), as the picture's
    ``payload`` body would be. Returns arrays of shape (samples, N, bodies, 3 and 4) (bodies:
    those of one bicycle, the world excluded, in model order, then the payload); empty along the
    bodies when not ``enabled``.
    """
    roots = model.body_rootid
    per = np.array([np.flatnonzero(roots == ix.frame) for ix in indices], dtype=np.intp)
    prefix = indices[0].prefix
    names = [model.body(int(j)).name[len(prefix) :] for j in per[0]] + ["payload"]
    count = max(b.count for b in bikes)
    if not enabled or count == 0:
        empty = (count, len(bikes), 0)
        return names, np.zeros((*empty, 3)), np.zeros((*empty, 4))
    data = mujoco.MjData(model)
    nb = per.shape[1]
    FB = np.array([ix.frame for ix in indices], dtype=np.intp)
    centre = np.zeros((count, len(bikes), 3))  # the payload's centre in its frame, as scheduled
    for i, b in enumerate(bikes):
        for k, load in sorted(b.sched.payload.items()):
            if k < count:
                centre[k:, i] = load[1]
    pos = np.empty((count, len(bikes), nb + 1, 3))
    quat = np.empty((count, len(bikes), nb + 1, 4))
    for k in range(count):
        data.qpos[:] = qpos_log[k]
        mujoco.mj_kinematics(model, data)
        pos[k, :, :nb] = data.xpos[per]
        quat[k, :, :nb] = data.xquat[per]
        frame_rot = data.xmat[FB].reshape(-1, 3, 3)
        pos[k, :, nb] = data.xpos[FB] + np.einsum("nij,nj->ni", frame_rot, centre[k])
        quat[k, :, nb] = data.xquat[FB]
    return names, pos, quat


def _result(
    b: _Bike,
    i: int,
    logs: tuple[np.ndarray, ...],
    poses: tuple[list[str], np.ndarray, np.ndarray],
    name: str,
    order: int,
    period: float,
    sub: int,
    wall: float,
    interrupted: bool = False,
) -> RunResult:
    """Assemble one bicycle's RunResult from its first ``count`` recorded samples (``logs``:
    :func:`_split_logs`, row ``i``)."""
    config, params = b.config, b.params
    n = b.count
    fell, diverged, reason = b.fell, b.diverged, b.reason
    sched = b.sched
    t = np.arange(n) * period
    tilt, tilt_rate, wheel_angle, wheel_speed, cmd, meas, applied, saturated = (
        a[i, :n].copy() for a in logs
    )
    K = motor_constant(params)
    a, R = params.a, params.R
    current = (applied - a * K * wheel_speed) / R
    steps = b.steps
    energy = 0.0
    if n > 1:
        m = n - 1
        mean_speed = 0.5 * (wheel_speed[:m] + wheel_speed[1 : m + 1])
        energy = float(np.sum(applied[:m] * (applied[:m] - a * K * mean_speed) / R) * period)
    if config.sensor.model == "imu":
        counts = encoder_counts(wheel_angle, config.sensor.encoder_ppr)
        speed_meas = encoder_speed(counts, config.sensor.encoder_ppr, period)
    else:
        speed_meas = wheel_speed.copy()
    c = np.cos(tilt)
    dist_force = sched.force[:n].copy()
    dist_torque = (sched.moment[:n] + sched.load_offset[:n] * params.g) * c
    body_names, all_pos, all_quat = poses
    body_pos, body_quat = all_pos[:n, i], all_quat[:n, i]
    events = [e for e in sched.events if e.time_s <= (t[-1] if n else 0.0) + 1e-12]
    fall_time = None
    if fell:
        fall_time = float(t[-1])
        events.append(
            Event(
                fall_time,
                "fell",
                f"|theta| passed {config.fall_limit_deg:g} deg",
                {"tilt_rad": float(tilt[-1])},
            )
        )
    if diverged:
        td = float(n * period) if n else 0.0
        events.append(Event(td, "diverged", f"simulation diverged: {reason}", {"reason": reason}))
    band = math.radians(config.settle_band_deg)
    settle = settling_time(t, tilt, band_rad=band, hold_s=config.settle_hold_s)
    limit = math.inf if config.supply_v is None else float(config.supply_v) / (a * K)
    to_limit, trend = drift(t, wheel_speed, limit) if settle is not None else (None, None)
    outcome = classify(
        t,
        tilt,
        fell=fell,
        diverged=diverged,
        band_rad=band,
        hold_s=config.settle_hold_s,
        time_to_limit_s=to_limit,
    )
    if settle is not None and not (fell or diverged):
        events.append(
            Event(
                settle,
                "settled",
                f"inside +-{config.settle_band_deg:g} deg for good",
                {"band_deg": config.settle_band_deg, "settling_time_s": settle},
            )
        )
    if outcome == "drifting":
        events.append(
            Event(
                float(t[-1]),
                "drifting",
                f"flywheel speed trends at {trend:.3g} rad/s^2 towards the {limit:.0f} rad/s "
                f"back-EMF limit (reached in about {to_limit:.0f} s)",
                {"slope_rad_s2": trend, "limit_rad_s": limit, "time_to_limit_s": to_limit},
            )
        )
    max_tilt = float(np.degrees(np.max(np.abs(tilt)))) if n else 0.0
    note = " (interrupted)" if interrupted else ""
    events.append(
        Event(
            float(t[-1]) if n else 0.0,
            "outcome",
            f"{name}: {outcome}{note}, max |theta| {max_tilt:.3g} deg",
            {"outcome": outcome, "interrupted": interrupted},
        )
    )
    events.sort(key=lambda e: (e.kind in ("drifting", "outcome"), e.kind == "outcome", e.time_s))
    return RunResult(
        controller=name,
        outcome=outcome,  # type: ignore[arg-type]
        time_s=t,
        tilt_rad=tilt,
        tilt_rate_rad_s=tilt_rate,
        tilt_measured_rad=meas,
        wheel_speed_rad_s=wheel_speed,
        wheel_speed_measured_rad_s=speed_meas,
        voltage_cmd_v=cmd,
        voltage_applied_v=applied,
        current_a=current,
        disturbance_force_n=dist_force,
        disturbance_torque_nm=dist_torque,
        body_names=body_names,
        body_pos_m=body_pos,
        body_quat_wxyz=body_quat,
        events=events,
        fall_time_s=fall_time,
        settling_time_s=settle,
        max_abs_tilt_deg=max_tilt,
        max_abs_voltage_v=float(np.max(np.abs(applied))) if n else 0.0,
        saturated_fraction=float(np.mean(saturated)) if n else 0.0,
        final_wheel_speed_rad_s=float(wheel_speed[-1]) if n else 0.0,
        energy_j=energy,
        physics_steps=steps * sub,
        wall_s=wall,
        seed=config.seed,
        controller_order=order,
        interrupted=interrupted,
        wheel_speed_trend_rad_s2=trend,
        drift_time_to_limit_s=to_limit,
    )
