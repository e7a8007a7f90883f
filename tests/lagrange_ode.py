"""An independent simulator of the bicycle for the tests: the nonlinear Lagrange ODE, not MuJoCo.

States ``x = [theta, theta_dot, phi_dot]`` (phi: the flywheel's angle relative to the frame).
With ``j = A_ - I2`` (``A_ = m1 h1^2 + m2 h2^2 + I1 + I2``, ``B_ = m1 h1 + m2 h2``), the motor
torque ``tau = a Km (U - a Ke phi_dot) / R`` acting between frame and flywheel, an external
moment ``Q`` about the contact line and point payloads ``(m, h, d)`` (height, lateral offset on the
+theta side)::

    (j + sum m (h^2 + d^2)) theta_ddot = B_ g sin(theta) + sum m g (h sin(theta) + d cos(theta))
                                         + Q - tau
    phi_ddot = tau / I2 - theta_ddot

(Lagrange with ``T = 1/2 j theta_dot^2 + 1/2 I2 (theta_dot + phi_dot)^2``, ``V = B_ g cos(theta)``;
linearised at the upright it is eq. (5), which a test checks). A lateral force F at height h
gives ``Q = F h cos(theta)``.

The loop around it is the one ``scenarios/README.md`` describes, written again here: at each
sample ``t_k = k T`` the tilt (ideal sensor), the controller (the library's discretised
controller with its anti-windup, :class:`~sbtwb_sim.discrete.LoopController`: the controller
is the thing under test, not the physics), the voltage window of the driver (the supply,
intersected with ``e_b +- R I_max`` around the back-EMF ``e_b = a Ke phi_dot`` when the bike
has a ``current_limit_a``), the optional one-sample delay, the voltage held over the period;
pushes and winds switched at samples (a push's force scaled so that its impulse is exact),
payloads put on and taken off at samples. The outcome follows the rules of
:mod:`sbtwb_sim.task.outcome`, written again here: ``fell`` past the fall limit; ``balanced``
when |theta| stays within the settle band from some sample to the end, over at least the last
``settle_hold_s``, and the flywheel does not drift; ``drifting`` when it settled but phi_dot's
acceleration persists over the last half of the run (the least-squares slopes of its early and
late quarters share a sign, the late one keeps at least half of the early one and each changes
the speed by more than five residual standard deviations over its quarter), moves the speed away
from zero and reaches the back-EMF limit ``supply_v / (a Ke)`` within 3600 s; ``upright``
otherwise.

The IMU case reads the gyro and accelerometer of the state at the start of the last integration sub-
step (as MuJoCo's sensors are evaluated) and feeds them to the library's complementary filter (a
sensor model, not physics). The ODE is integrated by classical RK4 with the config's physics step; a
test checks it against scipy's ``solve_ivp`` (DOP853).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sbtwb_sim.discrete import LoopController, discretize
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.sensors import ComplementaryImu
from sbtwb_sim.sim.config import SimConfig

_EPS_T = 1e-9
DRIFT_HORIZON_S = 3600.0  # scenarios/README.md: one hour of riding


@dataclass
class OdeRun:
    """The ODE's samples and its outcome (module docstring)."""

    time_s: np.ndarray
    tilt_rad: np.ndarray
    wheel_speed_rad_s: np.ndarray
    outcome: str
    max_abs_tilt_deg: float


def rhs(
    x: np.ndarray | list[float],
    u: float,
    moment: float,
    height_force: tuple[float, float],
    loads: list[tuple[float, float, float]],
    p: BikeParameters,
) -> tuple[float, float, float]:
    """``(theta_dot, theta_ddot, phi_ddot)`` at state ``x`` with voltage ``u`` [V].

    ``moment`` is an extra moment about the contact line [N m]; ``height_force`` a lateral force
    ``(F [N], h [m])`` whose moment is ``F h cos(theta)``; ``loads`` point masses ``(m, h, d)``.
    """
    th, thd, phd = x[0], x[1], x[2]
    s, c = math.sin(th), math.cos(th)
    j = p.m1 * p.h1**2 + p.m2 * p.h2**2 + p.I1
    grav = (p.m1 * p.h1 + p.m2 * p.h2) * p.g * s
    for m, h, d in loads:
        j += m * (h * h + d * d)
        grav += m * p.g * (h * s + d * c)
    tau = p.a * p.Km * (u - p.a * p.Ke * phd) / p.R
    f, h = height_force
    thdd = (grav + moment + f * h * c - tau) / j
    return thd, thdd, tau / p.I2 - thdd


def _rk4(x, h, args):
    k1 = rhs(x, *args)
    x2 = [x[i] + 0.5 * h * k1[i] for i in range(3)]
    k2 = rhs(x2, *args)
    x3 = [x[i] + 0.5 * h * k2[i] for i in range(3)]
    k3 = rhs(x3, *args)
    x4 = [x[i] + h * k3[i] for i in range(3)]
    k4 = rhs(x4, *args)
    return [x[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(3)]


def _sample_at(t: float, period: float) -> int:
    return max(0, math.ceil(t / period - _EPS_T))


def schedule(config: SimConfig, period: float, n: int):
    """Per sample: lateral forces ``[(F, h), ...]`` and active payloads ``[(m, h, d), ...]``."""
    forces: list[list[tuple[float, float]]] = [[] for _ in range(n)]
    for p in config.pushes:
        k0 = _sample_at(p.time_s, period)
        count = max(1, round(p.duration_s / period))
        f = p.force_n * p.duration_s / (count * period)
        for k in range(k0, min(k0 + count, n)):
            forces[k].append((f, p.height_m))
    for w in config.winds:
        for k in range(_sample_at(w.start_s, period), min(_sample_at(w.stop_s, period), n)):
            forces[k].append((w.force_n, w.height_m))
    loads: list[list[tuple[float, float, float]]] = [[] for _ in range(n)]
    for ld in config.loads:
        k1 = n if ld.remove_s is None else min(_sample_at(ld.remove_s, period), n)
        for k in range(_sample_at(ld.add_s, period), k1):
            loads[k].append((ld.mass_kg, ld.height_m, ld.offset_m))
    return forces, loads


def simulate_ode(
    config: SimConfig, controller, params: BikeParameters | None = None, *, integrator=None
) -> OdeRun:
    """Run the loop of ``config`` around the Lagrange ODE (module docstring).

    ``integrator(x, h, args) -> x_next`` replaces the RK4 step (the test against solve_ivp).
    """
    p = params or BikeParameters()
    step = integrator or _rk4
    period = 1.0 / config.loop.loop_rate_hz
    sub = round(period / config.loop.physics_dt_s)
    h = period / sub
    n = round(config.duration_s / period) + 1
    dc = discretize(controller, config.loop.loop_rate_hz, config.loop.discretization)
    ctrl = LoopController(dc, config.loop.anti_windup)
    imax = config.loop.current_limit_a
    forces, loads = schedule(config, period, n)
    vmax = math.inf if config.loop.supply_v is None else float(config.loop.supply_v)
    fall = math.radians(config.fall_limit_deg)
    imu = (
        ComplementaryImu(config.loop.sensor, period, n, config.seed)
        if config.loop.sensor.model == "imu"
        else None
    )
    r = float(config.loop.sensor.imu_height_m)

    x = [math.radians(config.theta0_deg), 0.0, 0.0]
    u_prev = 0.0
    # at k = 0 the sensors see the released bike with no voltage, force or payload yet
    sensed = _reading_at(x, 0.0, [], [], p, r) if imu is not None else None
    tilt, speed = [], []
    fell = False
    for k in range(n):
        th = x[0]
        if imu is not None:
            thm = imu.measure(k, *sensed)
        else:
            thm = th
        lo, hi = -vmax, vmax
        if imax is not None:  # |U - e_b| <= R I_max, inside the supply
            emf = p.a * p.Ke * x[2]
            lo, hi = max(-vmax, emf - p.R * imax), min(vmax, emf + p.R * imax)
            if lo > hi:
                lo = hi = vmax if emf > 0 else -vmax
        u, ua = ctrl.step((-thm,), lo, hi)
        if config.loop.delay_samples == 1:
            ua = min(max(u_prev, lo), hi)
        u_prev = u
        tilt.append(th)
        speed.append(x[2])
        if abs(th) > fall:
            fell = True
            break
        if k == n - 1:
            break
        args = (ua, 0.0, _folded(forces[k]), loads[k], p)
        for i in range(sub):
            if i == sub - 1 and imu is not None:
                sensed = _reading_at(x, ua, forces[k], loads[k], p, r)
            x = step(x, h, args)
    t = np.arange(len(tilt)) * period
    tilt_a, speed_a = np.asarray(tilt), np.asarray(speed)
    if fell:
        outcome = "fell"
    else:
        hold = t >= t[-1] - config.settle_hold_s - _EPS_T
        band = math.radians(config.settle_band_deg)
        if not np.all(np.abs(tilt_a[hold]) <= band):
            outcome = "upright"
        elif config.loop.supply_v is not None and _drifts(
            t, speed_a, config.loop.supply_v / (p.a * p.Ke)
        ):
            outcome = "drifting"
        else:
            outcome = "balanced"
    return OdeRun(t, tilt_a, speed_a, outcome, float(np.degrees(np.max(np.abs(tilt_a)))))


def _drifts(t: np.ndarray, w: np.ndarray, limit: float) -> bool:
    """A persistent phi_dot acceleration over the last half, away from zero, to +-limit in time."""
    t0 = t[-1] - 0.5 * (t[-1] - t[0]) - 1e-12
    tm = 0.5 * (t0 + t[-1])
    early, late = (t >= t0) & (t < tm), t >= tm
    s_e, c_e = np.polyfit(t[early], w[early], 1)
    s_l, w0 = np.polyfit(t[late] - t[-1], w[late], 1)  # w0: the late line at the end
    span = t[-1] - t[late][0]
    for slope, noise in (
        (s_e, np.std(w[early] - (s_e * t[early] + c_e))),
        (s_l, np.std(w[late] - (s_l * (t[late] - t[-1]) + w0))),
    ):
        if abs(slope) * span <= 5.0 * noise:
            return False
    if s_e * s_l <= 0.0 or abs(s_l) < 0.5 * abs(s_e) or s_l * w0 <= 0.0:
        return False
    return (limit - abs(w0)) / abs(s_l) <= DRIFT_HORIZON_S


def _folded(forces: list[tuple[float, float]]) -> tuple[float, float]:
    """Several lateral forces ``(F_i, h_i)`` as one ``(sum F_i, sum F_i h_i / sum F_i)``."""
    total = sum(f for f, _ in forces)
    if total == 0.0:
        return 0.0, 0.0
    return total, sum(f * hh for f, hh in forces) / total


def _reading_at(x, u, forces, loads, p, r):
    """Gyro x, accelerometer y and z [rad/s, m/s^2] at state x (sensors.py's conventions)."""
    _, thdd, _ = rhs(x, u, 0.0, _folded(forces), loads, p)
    return -x[1], -p.g * math.sin(x[0]) + r * thdd, p.g * math.cos(x[0]) - r * x[1] * x[1]
