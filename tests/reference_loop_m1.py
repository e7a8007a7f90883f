"""TEST-ONLY REFERENCE: the per-run loop of milestone 1 (commit 854ede5), on pieces of its own.

It is not used by the library (``sbtwb_sim.loop`` is the one loop: the batched kernel); the tests
compare the kernel with it to 1e-12 rad on every shipped scenario. It shares no code with the
loop under test: the model is the committed ``models/sbtwb.xml`` with the parameters written
into it, and the discretisation (scipy's), the controller and its anti-windup, the IMU, the
encoder and the outcome rules are written again here from their definitions; it takes from the
library only its inputs (the configs, the parameters) and the result's containers. Original
docstring:

The fixed-rate control loop: the bicycle in MuJoCo under a discretised controller.

One loop sample k (time ``t_k = k T``, ``T = 1 / loop_rate_hz``):

1. read the true state at ``t_k`` (``qpos``/``qvel``) and stop if theta is non-finite
   (``diverged``);
2. measure the tilt: the true theta (ideal sensor) or the IMU (MuJoCo's accelerometer and gyro,
   as evaluated at the start of the last physics sub-step, i.e. half a millisecond old with the
   defaults, plus noise, bias and quantisation, fused by the complementary filter);
3. ``e = w - theta_measured`` with ``w = 0``; ``u_k = R(z) e`` (one fused matrix-vector product);
   a non-finite ``u_k`` stops the run (``diverged``);
4. the applied voltage is ``u_k`` or, with ``delay_samples = 1``, ``u_{k-1}`` (0 at k = 0),
   clipped to ``+-supply_v`` (no clip when ``supply_v`` is None); it stays on for the whole period
   (zero-order hold, MuJoCo's ``ctrl``);
5. disturbances: the lateral force of every active push and wind as ``xfrc_applied`` on the frame
   (force along +y at the given height on the frame, expressed at the frame's centre of mass as
   the force plus the couple ``(h - h1) up x F``, updated with theta each sample); payload
   changes set the ``payload`` body's ``body_pos``/``body_mass``/``body_inertia``;
6. record, stop if ``|theta| > fall_limit_deg`` (``fell``), else ``T / physics_dt_s`` MuJoCo steps
   and a check of MuJoCo's warnings ``mjWARN_BADQACC`` and ``mjWARN_BADCTRL`` (``diverged``; the
   others, BADQPOS and BADQVEL, leave a non-finite state that step 1 catches, and all four are
   checked again at the end). MuJoCo's auto-reset is disabled in the model, so nothing is reset.

Summary figures: ``max_abs_voltage_v`` is the largest applied |U| (after the supply limit);
``saturated_fraction`` the share of samples whose held command exceeded the supply;
``physics_steps`` the MuJoCo steps actually taken (none after the last sample).

Timing of disturbances: everything switches at loop samples. A push acts on the samples
``t_k`` in ``[time_s, time_s + duration_s)`` rounded to whole periods (at least one); its force is
scaled by ``duration_s / (n T)`` so that the impulse is exactly ``force_n * duration_s``. Loads go
on at the first sample at or after ``add_s`` and off at the first one at or after ``remove_s``.

Derived records, computed after the loop from the recorded samples (they do not feed back):
the motor current ``i_k = (U_k - a K phi_dot_k) / R`` (MuJoCo's dcmotor without inductance, K =
sqrt(Km Ke); a test checks it equals MuJoCo's actuator force / K), the energy drawn from the
supply ``sum_k U_k (U_k - a K (phi_dot_k + phi_dot_{k+1}) / 2) / R T`` (trapezoidal in the current
over each held period), the encoder, the disturbance moment about the contact line. Outcomes and
the settling time: :mod:`sbtwb_sim.task.outcome` (written again below).
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import mujoco
import numpy as np
import scipy.linalg
import scipy.signal

from sbtwb_sim.controllers import SIGNALS
from sbtwb_sim.errors import InputError
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.sim.config import LoadChange, SimConfig, loop_timing
from sbtwb_sim.task.result import Event, RunResult

__all__ = ["SimulationInterrupted", "simulate", "simulate_batch", "voltage_bounds"]

# ---------------------------------------------------------------------------------------------
# The pieces the loop is built from, written again here from their definitions (the committed
# MJCF, scipy's discretisation, the anti-windup formulas, the MPU-6050 and encoder models, the
# outcome rules), so that this reference shares no code with the loop under test.
# ---------------------------------------------------------------------------------------------

_MODEL_XML = Path(__file__).resolve().parent.parent / "models" / "sbtwb.xml"
_GYRO_LSB = math.radians(1.0 / 131.0)  # MPU-6050 at +-250 deg/s [rad/s]
_ACCEL_LSB = 9.80665 / 16384.0  # MPU-6050 at +-2 g [m/s^2]
_STARTUP_SAMPLES = 100
_ENCODER_WINDOW_S = 0.02
_DRIFT_HORIZON_S = 3600.0
_DRIFT_MIN_SAMPLES = 10


def _text(*xs: float) -> str:
    return " ".join(repr(float(x)) for x in xs)


def _load_model(params: BikeParameters, supply_v: float | None) -> mujoco.MjModel:
    """The committed ``models/sbtwb.xml`` with the bicycle's parameters written into it."""
    root = ET.parse(_MODEL_XML).getroot()
    length = 1.19  # the frame's length [m] (its other two moments are a guess; they do not act)
    i_long = params.m1 * length**2 / 12
    thick = 0.03  # the flywheel's thickness [m]
    i_diam = params.I2 / 2 + params.m2 * thick**2 / 12
    root.find("option").set("gravity", _text(0, 0, -params.g))
    frame = root.find(".//body[@name='frame']")
    frame.find("inertial").attrib.update(
        pos=_text(0, 0, params.h1),
        mass=repr(float(params.m1)),
        diaginertia=_text(params.I1, i_long + 0.5 * params.I1, i_long),
    )
    flywheel = frame.find("body[@name='flywheel']")
    flywheel.set("pos", _text(0, 0, params.h2))
    flywheel.find("inertial").attrib.update(
        mass=repr(float(params.m2)), diaginertia=_text(params.I2, i_diam, i_diam)
    )
    root.find(".//dcmotor").attrib.update(
        gear=repr(float(params.a)),
        motorconst=_text(params.Km, params.Ke),
        resistance=repr(float(params.R)),
    )
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    motor = model.actuator("motor").id
    model.actuator_ctrllimited[motor] = supply_v is not None
    model.actuator_ctrlrange[motor] = (0.0, 0.0) if supply_v is None else (-supply_v, supply_v)
    return model


class _Index:
    """The addresses the loop uses, looked up by name."""

    def __init__(self, model: mujoco.MjModel) -> None:
        tilt, wheel = model.joint("tilt"), model.joint("flywheel")
        self.tilt_qpos, self.tilt_dof = int(tilt.qposadr[0]), int(tilt.dofadr[0])
        self.wheel_qpos, self.wheel_dof = int(wheel.qposadr[0]), int(wheel.dofadr[0])
        self.motor = int(model.actuator("motor").id)
        self.imu_site = int(model.site("imu").id)
        self.frame = int(model.body("frame").id)
        self.payload = int(model.body("payload").id)
        self.accel = int(model.sensor("imu_accel").adr[0])
        self.gyro = int(model.sensor("imu_gyro").adr[0])


def _motor_constant(params: BikeParameters) -> float:
    return math.sqrt(params.Km * params.Ke)  # MuJoCo's dcmotor: one K for torque and back-EMF


def _inputs(system: control.StateSpace) -> tuple[str, ...]:
    labels = list(system.input_labels)
    if len(labels) == 1 and labels[0] not in SIGNALS:
        return ("tilt_error",)
    return tuple(labels)


class _Controller:
    """The controller discretised with scipy and run as ``[x+; u] = M [x; y]``, with the
    anti-windup correction ``x+ += L (u_a - u)``: conditioning ``L = B D^T / (D D^T)`` (the
    back-calculation gain when D = 0), back-calculation ``L = A P C^T / (C P C^T + 1)`` with P
    from the DARE with unit weights, none ``L = 0``."""

    def __init__(self, system: control.StateSpace, rate_hz: float, method: str, scheme: str):
        ss = control.ss(system)
        self.inputs = _inputs(ss)
        n, m = ss.nstates, ss.ninputs
        self.order = n
        A, B, C, D = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (ss.A, ss.B, ss.C, ss.D))
        if n:
            how = {"tustin": "bilinear", "zoh": "zoh"}[method]
            A, B, C, D, _ = scipy.signal.cont2discrete((A, B, C, D), 1.0 / rate_hz, method=how)
        else:
            A, B, C = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((1, 0))
        self.M = np.block([[A.reshape(n, n), B.reshape(n, m)], [C.reshape(1, n), D.reshape(1, m)]])
        self.gain = None
        if scheme != "none" and n:
            dd = float((D @ D.T)[0, 0])
            if scheme == "conditioning" and math.sqrt(dd) > 1e-12 * max(1.0, np.abs(self.M).max()):
                self.gain = (B @ D.T).ravel() / dd
            else:
                P = scipy.linalg.solve_discrete_are(A.T, C.T, np.eye(n), np.eye(1))
                self.gain = (A @ P @ C.T / (C @ P @ C.T + 1.0)[0, 0]).ravel()
        self._xy = np.zeros(n + m)

    def reset(self) -> None:
        self._xy[:] = 0.0

    def step(self, y: Sequence[float], lo: float, hi: float) -> tuple[float, float]:
        n = self.order
        self._xy[n:] = y
        out = np.einsum("kj,j->k", self.M, self._xy)
        u = float(out[n])
        ua = min(max(u, lo), hi)
        if self.gain is not None and ua != u:
            out[:n] += self.gain * (ua - u)
        self._xy[:n] = out[:n]
        return u, ua


class _Imu:
    """The MPU-6050 (noise, bias, quantisation) and the complementary filter, started from the
    mean accelerometer tilt of a start-up calibration; one noise stream per channel."""

    def __init__(self, sensor, period: float, n: int, seed: int) -> None:
        gyro, accel, startup = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
        )
        tau = sensor.filter_time_constant_s
        self.period, self.alpha = period, tau / (tau + period)
        self.gyro = gyro.standard_normal(n) * sensor.gyro_noise_rad_s + sensor.gyro_bias_rad_s
        self.accel = accel.standard_normal((n, 3)) * sensor.accel_noise_m_s2
        self.startup = startup.standard_normal((_STARTUP_SAMPLES, 3)) * sensor.accel_noise_m_s2
        self.estimate: float | None = None
        self.rate = 0.0

    @staticmethod
    def _accel(a: np.ndarray | float) -> np.ndarray:
        return np.rint(np.multiply(a, 1.0 / _ACCEL_LSB)) * _ACCEL_LSB

    def measure(self, k: int, omega_x: float, a_y: float, a_z: float) -> float:
        rate = float(np.rint((omega_x + self.gyro[k]) * (1.0 / _GYRO_LSB)) * -_GYRO_LSB)
        ay, az = self._accel(a_y + self.accel[k, 1]), self._accel(a_z + self.accel[k, 2])
        theta_acc = float(np.arctan2(-ay, az))
        if self.estimate is None:
            ys, zs = self._accel(a_y + self.startup[:, 1]), self._accel(a_z + self.startup[:, 2])
            self.estimate = float(np.mean(np.arctan2(-ys, zs)))
        estimate = (self.period * rate + self.estimate) * self.alpha
        self.estimate = estimate + theta_acc * (1.0 - self.alpha)
        self.rate = rate
        return self.estimate


def _encoder_counts(angle: np.ndarray | float, ppr: int) -> np.ndarray:
    return np.rint(np.multiply(angle, ppr / (2 * math.pi)))


class _Encoder:
    """The flywheel encoder's online speed: the count difference over a 20 ms window."""

    def __init__(self, ppr: int, period: float) -> None:
        self.ppr, self.window = ppr, max(1, round(_ENCODER_WINDOW_S / period))
        self.per_count = 2 * math.pi / (ppr * self.window * period)
        self.counts: list[float] = []

    def measure(self, angle: float) -> float:
        c = float(_encoder_counts(angle, self.ppr))
        self.counts.append(c)
        back = self.counts[max(len(self.counts) - 1 - self.window, 0)]
        return (c - back) * self.per_count


def _encoder_speed(angle: np.ndarray, ppr: int, period: float) -> np.ndarray:
    c = _encoder_counts(angle, ppr)
    w = max(1, round(_ENCODER_WINDOW_S / period))
    return (c - c[np.maximum(np.arange(c.size) - w, 0)]) * (2 * math.pi / (ppr * w * period))


def settling_time(t: np.ndarray, tilt: np.ndarray, *, band_rad: float, hold_s: float):
    """The first sample from which ``|theta| <= band`` holds to the end, if that stretch covers
    the last ``hold_s``; None otherwise."""
    a = np.abs(tilt)
    if t.size == 0 or not np.all(np.isfinite(a)) or not a[-1] <= band_rad:
        return None
    outside = np.flatnonzero(~(a <= band_rad))
    entry = float(t[0] if outside.size == 0 else t[outside[-1] + 1])
    first_held = t[np.searchsorted(t, t[-1] - hold_s - 1e-12)]
    return None if entry > first_held else entry


def drift(t: np.ndarray, w: np.ndarray, limit: float):
    """The flywheel's persistent acceleration over the last half of the run (the rule of
    sbtwb_sim.task.outcome, written again): (time to the back-EMF limit at the late quarter's
    slope when it is significant, persists and moves away from zero, or None; that slope, or
    None when too few samples)."""
    if t.size == 0:
        return None, None
    t0 = t[-1] - 0.5 * (t[-1] - t[0]) - 1e-12
    tm = 0.5 * (t0 + t[-1])
    early, late = (t >= t0) & (t < tm), t >= tm
    if min(early.sum(), late.sum()) < _DRIFT_MIN_SAMPLES or not np.all(np.isfinite(w[t >= t0])):
        return None, None
    s_e, c_e = (float(x) for x in np.polyfit(t[early], w[early], 1))
    s_l, end = (float(x) for x in np.polyfit(t[late] - t[-1], w[late], 1))
    noise_e = float(np.std(w[early] - (s_e * t[early] + c_e)))
    noise_l = float(np.std(w[late] - (s_l * (t[late] - t[-1]) + end)))
    ww = w[late]
    last = float(np.mean(ww[-max(_DRIFT_MIN_SAMPLES, ww.size // 10) :]))
    span = t[-1] - t[late][0]
    quiet = abs(s_e) * span <= 5.0 * noise_e or abs(s_l) * span <= 5.0 * noise_l
    if not math.isfinite(limit) or quiet:
        return None, s_l
    if s_e * s_l <= 0.0 or abs(s_l) < 0.5 * abs(s_e) or s_l * end <= 0.0 or s_l * last <= 0.0:
        return None, s_l
    return max(0.0, (limit - abs(end)) / abs(s_l)), s_l


def classify(t, tilt, *, fell, diverged, band_rad, hold_s, time_to_limit_s=None) -> str:
    if diverged:
        return "diverged"
    if fell:
        return "fell"
    if settling_time(t, tilt, band_rad=band_rad, hold_s=hold_s) is None:
        return "upright"
    if time_to_limit_s is not None and time_to_limit_s <= _DRIFT_HORIZON_S:
        return "drifting"
    return "balanced"


_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS", "mjWARN_BADCTRL")
_EPS_T = 1e-9


class SimulationInterrupted(Exception):
    """Ctrl-C during :func:`simulate`; ``partial`` holds the run up to the interruption.

    Attributes
    ----------
    partial : RunResult
        Every sample completed before the interruption, judged by the same rules.
    """

    def __init__(self, partial: RunResult) -> None:
        t_end = float(partial.time_s[-1]) if partial.time_s.size else 0.0
        super().__init__(f"simulation interrupted at t = {t_end:.3f} s")
        self.partial = partial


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
    implementation: Any = None,
) -> RunResult:
    """Run one controller in one experiment.

    Parameters
    ----------
    config : SimConfig
        The experiment (initial tilt, loop, supply, anti-windup, sensors, disturbances, outcome
        rules).
    controller : control.StateSpace or None
        Continuous-time controller from its measured signals (``input_labels``, see
        :data:`sbtwb_sim.controllers.SIGNALS`; one unnamed input is the tilt error e [rad]) to
        the voltage U [V], e.g. from :func:`sbtwb_sim.controllers.load`; discretised here at
        ``config.loop.loop_rate_hz`` and run with ``config.loop.anti_windup``. May be None when
        ``implementation`` is given.
    name : str
        The controller's name, for the result.
    params : BikeParameters, optional
        The bicycle (Table I by default), including the driver's ``current_limit_a``.
    progress : callable, optional
        Called with the fraction done (0..1) about a hundred times per run.
    implementation : object, optional
        Replaces the library's own discretised controller (the protocol of
        :mod:`sbtwb_sim.discrete`); it is reset before the run.

    Returns
    -------
    RunResult
        Every sample from t = 0 to the end (or the fall); see :mod:`sbtwb_sim.task.result`.

    Raises
    ------
    InputError
        A controller the loop cannot run (the key and the value are named).
    SimulationInterrupted
        On KeyboardInterrupt; ``.partial`` holds the run so far.
    """
    params = params or BikeParameters()
    period, sub, n = loop_timing(config)
    if implementation is None:
        if controller is None:
            raise InputError("needs a controller or an implementation", key="controller")
        impl: Any = _Controller(
            controller,
            config.loop.loop_rate_hz,
            config.loop.discretization,
            config.loop.anti_windup,
        )
    else:
        impl = implementation
    impl.reset()
    inputs = tuple(impl.inputs)
    for signal in inputs:
        if signal not in SIGNALS:
            raise InputError(
                f"unknown signal (known: {', '.join(SIGNALS)})", key="inputs", value=signal
            )
    order = int(impl.order)
    sched = _schedule(config, period, n)
    model = _load_model(params, config.loop.supply_v)
    model.opt.timestep = config.loop.physics_dt_s
    idx = _Index(model)
    model.site_pos[idx.imu_site] = (0.0, 0.0, float(config.loop.sensor.imu_height_m))
    data = mujoco.MjData(model)
    data.qpos[idx.tilt_qpos] = math.radians(config.theta0_deg)
    mujoco.mj_forward(model, data)

    imu = config.loop.sensor.model == "imu"
    sensor = _Imu(config.loop.sensor, period, n, config.seed) if imu else None
    encoder = (
        _Encoder(config.loop.sensor.encoder_ppr, period)
        if imu and "wheel_speed" in inputs
        else None
    )
    fall = math.radians(config.fall_limit_deg)
    vmax = math.inf if config.loop.supply_v is None else float(config.loop.supply_v)
    imax = config.loop.current_limit_a
    emf = params.a * _motor_constant(params)  # back-EMF per rad/s of the flywheel [V s/rad]
    supply, resistance = config.loop.supply_v, params.R
    delay = config.loop.delay_samples == 1
    h1 = params.h1

    # Preallocated records (one row per sample).
    qpos_log = np.empty((n, model.nq))
    qvel_log = np.empty((n, model.nv))
    xpos_log = np.empty((n, model.nbody, 3))
    xquat_log = np.empty((n, model.nbody, 4))
    cmd = [0.0] * n
    meas = [0.0] * n
    applied_log = [0.0] * n
    limited_log = [False] * n

    # Local names: attribute lookups cost more than the arithmetic.
    qpos, sd, ctrl, xfrc = data.qpos, data.sensordata, data.ctrl, data.xfrc_applied
    xpos, xquat = data.xpos, data.xquat
    qvel = data.qvel
    ti, ui, fb = idx.tilt_qpos, idx.motor, idx.frame
    td, wq, wd = idx.tilt_dof, idx.wheel_qpos, idx.wheel_dof
    gx, ay_i, az_i = idx.gyro, idx.accel + 1, idx.accel + 2
    step_controller = impl.step
    step, cos, isfinite = mujoco.mj_step, math.cos, math.isfinite
    measure = sensor.measure if sensor is not None else None
    simple = inputs == ("tilt_error",)
    active, force, moment = sched.active, sched.force.tolist(), sched.moment.tolist()
    payload_at = sched.payload
    body_pos, body_mass, body_inertia = model.body_pos, model.body_mass, model.body_inertia
    pb = idx.payload
    warns = [data.warning[int(getattr(mujoco.mjtWarning, w))] for w in _WARNINGS]
    bad_qacc, bad_ctrl = warns[0], warns[3]
    every = max(1, (n - 1) // 100)
    next_report = every if progress is not None else n + 1

    u_prev = 0.0
    was_active = False
    fell = diverged = False
    reason = ""
    done = 0  # samples fully recorded
    messages: list[str] = []  # MuJoCo's warnings, caught instead of written to MUJOCO_LOG.TXT
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    t_wall = time.perf_counter()
    try:
        for k in range(n):
            th = qpos.item(ti)  # Python floats: numpy scalars make the arithmetic 5x slower
            if not isfinite(th):
                diverged, reason = True, "non-finite tilt"
                break
            if measure is not None:
                s = sd.tolist()
                thm = measure(k, s[gx], s[ay_i], s[az_i])
            else:
                thm = th
            if imax is None:
                lo, hi = -vmax, vmax
            else:
                lo, hi = voltage_bounds(supply, imax, emf * qvel.item(wd), resistance)
            if simple:
                y: tuple[float, ...] = (-thm,)
            else:
                y = _measurements(inputs, thm, sensor, encoder, qpos, qvel, td, wq, wd)
            u, ua = step_controller(y, lo, hi)
            if u - u != 0.0:  # inf or nan
                diverged, reason = True, "non-finite controller output"
                break
            if delay:
                held, u_prev = u_prev, u
                ua = hi if held > hi else (lo if held < lo else held)
            else:
                held = u
            ctrl[ui] = ua
            if active[k]:
                f = force[k]
                xfrc[fb, 1] = f
                xfrc[fb, 3] = -(moment[k] - f * h1) * cos(th)
                was_active = True
            elif was_active:
                xfrc[fb, 1] = 0.0
                xfrc[fb, 3] = 0.0
                was_active = False
            if k in payload_at:
                mass, pos, inertia = payload_at[k]
                body_mass[pb] = mass
                body_pos[pb] = pos
                body_inertia[pb] = inertia
            qpos_log[k] = qpos
            qvel_log[k] = qvel
            xpos_log[k] = xpos
            xquat_log[k] = xquat
            cmd[k] = u
            meas[k] = thm
            applied_log[k] = ua
            limited_log[k] = ua != held
            done = k + 1
            if not -fall <= th <= fall:
                fell = True
                break
            if k == n - 1:
                break
            step(model, data, sub)
            if bad_qacc.number or bad_ctrl.number:  # MuJoCo zeroes a bad ctrl: never go on
                label = "mjWARN_BADQACC" if bad_qacc.number else "mjWARN_BADCTRL"
                diverged, reason = True, f"MuJoCo warning {label}"
                break
            if k >= next_report:
                progress(k / (n - 1))  # type: ignore[misc]
                next_report += every
    except KeyboardInterrupt:
        wall = time.perf_counter() - t_wall
        rec = _Records(
            done,
            qpos_log,
            qvel_log,
            xpos_log,
            xquat_log,
            cmd,
            meas,
            applied_log,
            limited_log,
            fell,
            diverged,
            reason,
        )
        partial = _result(config, params, name, order, model, sched, period, sub, rec, wall, True)
        raise SimulationInterrupted(partial) from None
    finally:
        mujoco.set_mju_user_warning(previous_handler)
    wall = time.perf_counter() - t_wall
    if not diverged:
        for w, label in zip(warns, _WARNINGS, strict=True):
            if w.number:
                diverged, reason = True, f"MuJoCo warning {label}"
                break
    if diverged and messages:
        reason += f" ({messages[0].strip()})"
    if progress is not None:
        progress(1.0)
    rec = _Records(
        done,
        qpos_log,
        qvel_log,
        xpos_log,
        xquat_log,
        cmd,
        meas,
        applied_log,
        limited_log,
        fell,
        diverged,
        reason,
    )
    return _result(config, params, name, order, model, sched, period, sub, rec, wall)


def simulate_batch(
    configs: Sequence[SimConfig],
    controller: control.StateSpace,
    *,
    name: str,
    params: Sequence[BikeParameters] | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[RunResult]:
    """Run one controller on many bicycles (interface 3 of the batched kernel).

    Parameters
    ----------
    configs : sequence of SimConfig
        One experiment per bicycle.
    controller : control.StateSpace
        The continuous-time controller, as for :func:`simulate`.
    name : str
        The controller's name, for every result.
    params : sequence of BikeParameters, optional
        One bicycle per config (Table I for all by default).
    progress : callable, optional
        Called with the fraction of the batch done (0..1).

    Returns
    -------
    list of RunResult
        One per config, in order; each exactly what :func:`simulate` returns for it.

    Notes
    -----
    This is the interface of the batched stepping kernel (issue 10 item 3); for now the bicycles
    are simulated one after another through :func:`simulate`, so every result is exactly the
    single run's. Ctrl-C raises :class:`SimulationInterrupted` for the run in progress.
    """
    if params is not None and len(params) != len(configs):
        raise InputError(
            f"needs one BikeParameters per config ({len(configs)})",
            key="params",
            value=len(params),
        )
    total = max(1, len(configs))
    out = []
    for i, config in enumerate(configs):
        bike = params[i] if params is not None else None

        def report(fraction: float, i: int = i) -> None:
            if progress is not None:
                progress((i + fraction) / total)

        out.append(simulate(config, controller, name=name, params=bike, progress=report))
    return out


def _measurements(
    inputs: tuple[str, ...],
    thm: float,
    sensor: _Imu | None,
    encoder: _Encoder | None,
    qpos: np.ndarray,
    qvel: np.ndarray,
    td: int,
    wq: int,
    wd: int,
) -> tuple[float, ...]:
    """The controller's measured signals at this sample (``scenarios/README.md``, [sensor]).

    ``tilt_rate`` is the true theta_dot with the ideal sensor, the gyro reading (noise, bias,
    quantisation, as the filter saw it) with the IMU; ``wheel_speed`` the true phi_dot with the
    ideal sensor, the encoder's online estimate with the IMU.
    """
    out = []
    for signal in inputs:
        if signal == "tilt_error":
            out.append(-thm)
        elif signal == "tilt":
            out.append(thm)
        elif signal == "tilt_rate":
            out.append(sensor.rate if sensor is not None else qvel.item(td))
        else:  # wheel_speed
            out.append(encoder.measure(qpos.item(wq)) if encoder is not None else qvel.item(wd))
    return tuple(out)


@dataclass
class _Records:
    """What the loop recorded: the first ``count`` rows are complete."""

    count: int
    qpos: np.ndarray
    qvel: np.ndarray
    xpos: np.ndarray
    xquat: np.ndarray
    cmd: list[float]
    meas: list[float]
    applied: list[float]
    limited: list[bool]
    fell: bool
    diverged: bool
    reason: str


def _result(
    config: SimConfig,
    params: BikeParameters,
    name: str,
    order: int,
    model: mujoco.MjModel,
    sched: _Schedule,
    period: float,
    sub: int,
    rec: _Records,
    wall: float,
    interrupted: bool = False,
) -> RunResult:
    """Assemble the RunResult from the first ``count`` recorded samples."""
    idx = _Index(model)
    n = rec.count
    qpos_log, qvel_log, xpos_log, xquat_log = rec.qpos, rec.qvel, rec.xpos, rec.xquat
    fell, diverged, reason = rec.fell, rec.diverged, rec.reason
    t = np.arange(n) * period
    tilt = qpos_log[:n, idx.tilt_qpos].copy()
    tilt_rate = qvel_log[:n, idx.tilt_dof].copy()
    wheel_angle = qpos_log[:n, idx.wheel_qpos]
    wheel_speed = qvel_log[:n, idx.wheel_dof].copy()
    cmd = np.asarray(rec.cmd[:n], dtype=float)
    meas = np.asarray(rec.meas[:n], dtype=float)
    applied = np.asarray(rec.applied[:n], dtype=float)
    saturated = np.asarray(rec.limited[:n], dtype=bool)
    K = _motor_constant(params)
    a, R = params.a, params.R
    current = (applied - a * K * wheel_speed) / R
    steps = max(n - 1, 0)  # periods actually simulated (no step after the last sample)
    if diverged and n:
        steps = n  # the step after the last good sample was taken and went bad
    energy = 0.0
    if n > 1:
        m = n - 1
        mean_speed = 0.5 * (wheel_speed[:m] + wheel_speed[1 : m + 1])
        energy = float(np.sum(applied[:m] * (applied[:m] - a * K * mean_speed) / R) * period)
    if config.loop.sensor.model == "imu":
        speed_meas = _encoder_speed(wheel_angle, config.loop.sensor.encoder_ppr, period)
    else:
        speed_meas = wheel_speed.copy()
    c = np.cos(tilt)
    dist_force = sched.force[:n].copy()
    dist_torque = (sched.moment[:n] + sched.load_offset[:n] * params.g) * c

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
    limit = math.inf if config.loop.supply_v is None else float(config.loop.supply_v) / (a * K)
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
    bodies = list(range(1, model.nbody))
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
        body_names=[model.body(b).name for b in bodies],
        body_pos_m=xpos_log[:n, 1:].copy(),
        body_quat_wxyz=xquat_log[:n, 1:].copy(),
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
