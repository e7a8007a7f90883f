"""The identification model: a log cut into short windows, each replayed in MuJoCo.

**Multiple shooting with the window states projected out.** The bicycle is open-loop unstable
(its upright pole is real and positive), so a replay of a whole log under the logged voltage
diverges within a second whatever the parameters. The log is cut into windows of ``window_s``;
each window is a MuJoCo rollout under the logged voltage from its own initial state ``z = (theta,
theta_dot, phi_dot)``, and the encoder's offset. Those initial states are nuisance parameters:
for given bicycle parameters the residual is nearly linear in them, so they are eliminated by
linear least squares (variable projection): the residual handed to the optimiser is ``(I - J
J^+) r(z0)``, with ``J = dr/dz`` by finite differences at the linearisation points ``z0``. The
points and ``J`` are recomputed at the current estimate between the optimiser's rounds (at a
fixed point ``z0`` is the optimum and the gradient is the full problem's). With
``exact_states`` each evaluation replays every window once more from its projected state
``z0 - J^+ r(z0)`` (one Gauss-Newton step) and projects that residual: Coulomb friction makes the
residual non-smooth in a window's initial flywheel speed where the flywheel reverses, and the
linear projection alone biases the back-EMF term there.

**Measurement model** (the loop's own convention, ``sbtwb_sim.ident.simlog``): physics at the
log's period T (RK4 has converged there); the IMU's reading at sample k is MuJoCo's gyro and
accelerometer at ``t_k - T/2 - delay`` under the voltage of sample k-1 (interpolated between
physics steps, the accelerometer's step with the voltage taken out by its sensitivity per volt),
plus the biases; the encoder the flywheel angle at ``t_k``; the current
``(U_k - a K phi_dot_k) / R``. Each channel is divided by its noise level.

**The bicycle realised.** The fit's physical parameters are the gravity moment ``B = m1 h1 +
m2 h2`` [kg m] (times g the gravity term), the inertia about the contact line ``A = m1 h1^2 + m2
h2^2 + I1 + I2`` [kg m^2], the flywheel's ``I2``, the motor constant ``K = Km = Ke``, ``R``, the
friction ``b_v``, ``tau_c``; a :class:`~sbtwb_sim.plant.BikeParameters` with them keeps the prior's
``m2``, ``h2``, ``a``, ``g`` (and ``m1`` unless :func:`realise` must move it) and sets ``h1`` and
``I1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np
from mujoco import rollout

from ..physics.hinge import HingeModel
from ..plant import BikeParameters
from .logfile import Log

__all__ = ["DYNAMIC", "NAMES", "SCALES", "Problem", "Windows", "realise"]

NAMES: tuple[str, ...] = (
    "B",
    "A",
    "I2",
    "K",
    "R",
    "b_v",
    "tau_c",
    "gyro_bias",
    "accel_bias_y",
    "accel_bias_z",
    "delay",
)
"""The fit's parameters, in the vector's order."""

DYNAMIC = NAMES[:7]
"""The parameters a rollout depends on (the others act on the readings only)."""

SCALES: dict[str, float] = {
    "b_v": 1e-3,
    "tau_c": 1e-2,
    "gyro_bias": 1e-3,
    "accel_bias_y": 1e-2,
    "accel_bias_z": 1e-2,
    "delay": 1e-3,
}
"""SI value per unit of the optimiser's variable (the others are multiples of the prior)."""

MAX_DELAY_S = 0.01
"""The largest sensor delay the fit considers [s]."""

_Z_STEP = np.array([1e-4, 1e-3, 1e-2])  # finite-difference steps of theta, theta_dot, phi_dot


def realise(prior: BikeParameters, values: dict[str, float]) -> BikeParameters:
    """The bicycle of the fit's physical values (SI, module docstring) over ``prior``.

    ``h1`` carries ``B - m2 h2`` and ``I1`` the rest of ``A``; when that rest would leave less
    than a twentieth of ``A - m2 h2^2 - I2`` to ``I1``, ``m1`` grows (with ``m1 h1`` kept) so
    that every inertia stays positive: the hinge model depends on the masses and heights only
    through ``A`` and ``B``, so the dynamics are the same.
    """
    p = prior
    b1 = max(values["B"] - p.m2 * p.h2, 1e-6)  # m1 h1 [kg m]
    rest = max(values["A"] - p.m2 * p.h2**2 - values["I2"], 1e-9)  # m1 h1^2 + I1 [kg m^2]
    m1 = p.m1
    if b1 * b1 / m1 > 0.95 * rest:
        m1 = b1 * b1 / (0.95 * rest)
    k = values["K"]
    return replace(
        p,
        m1=m1,
        h1=b1 / m1,
        I1=rest - b1 * b1 / m1,
        I2=values["I2"],
        Km=k,
        Ke=k,
        R=values["R"],
        b_v=max(values["b_v"], 0.0),
        tau_c=max(values["tau_c"], 0.0),
    )


@dataclass(frozen=True)
class Windows:
    """The windows: their first samples, length ``length`` samples, compared from ``skip``."""

    starts: np.ndarray
    length: int
    skip: int

    @classmethod
    def of(cls, samples: int, period_s: float, window_s: float) -> Windows:
        """Consecutive windows over ``samples`` samples (empty when the log is too short)."""
        length = max(2, round(window_s / period_s))
        skip = 1 + math.ceil(MAX_DELAY_S / period_s)
        starts = np.arange(0, samples - length, length)
        return cls(starts, length, min(skip, length - 1))


class Problem:
    """The residual of a log under the fit's parameters (module docstring).

    Parameters
    ----------
    log : Log
        The measurements (its period is the loop's).
    prior : BikeParameters
        The prior bicycle: the starting point and the fixed masses and heights.
    window_s : float
        The window length [s].
    sigma : dict
        Noise level of each channel (``gyro`` [rad/s], ``accel_y``, ``accel_z`` [m/s^2],
        ``encoder`` [rad], ``current`` [A]).
    """

    def __init__(
        self, log: Log, prior: BikeParameters, window_s: float, sigma: dict[str, float]
    ) -> None:
        self.log, self.prior, self.sigma = log, prior, dict(sigma)
        self.period = log.period_s
        self.dt = self.period
        self.windows = Windows.of(log.time_s.size, self.period, window_s)
        self.use_current = log.current_a is not None
        w = self.windows
        idx = w.starts[:, None] + np.arange(w.length + 1)[None, :]
        self._idx = idx  # samples of each window, (windows, length + 1)
        self._m = np.arange(w.skip, w.length + 1)  # compared samples within a window
        self._u = log.voltage_v[idx]
        self.control = self._u[:, :, None]  # one physics step per sample
        self.z0 = self._initial_guess()
        self.jz: np.ndarray | None = None
        self.exact_states = False  # replay each window from its projected state (fit.identify)
        self._cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._model, self._ix = HingeModel().build([prior], [None])

    def _initial_guess(self) -> np.ndarray:
        """Window states from the readings (gyro rate, accelerometer tilt, encoder speed)."""
        log, s = self.log, self.windows.starts
        theta = np.arctan2(-log.accel_y_m_s2[s], log.accel_z_m_s2[s])
        rate = -log.gyro_x_rad_s[s]
        ang = log.wheel_angle_rad
        hi = np.minimum(s + 10, ang.size - 1)
        lo = np.maximum(s - 10, 0)
        speed = (ang[hi] - ang[lo]) / ((hi - lo) * self.period)
        return np.column_stack([theta, rate, speed])

    @property
    def size(self) -> int:
        """The number of windows."""
        return int(self.windows.starts.size)

    def _build(self, bike: BikeParameters) -> mujoco.MjModel:
        model, (ix,) = HingeModel().build([bike], [None])
        model.opt.timestep = self.dt
        model.site_pos[ix.imu_site] = (0.0, 0.0, float(self.log.imu_height_m))
        self._ix = ix
        data = mujoco.MjData(model)
        readings = []
        for u in (1.0, -1.0):  # the accelerometer per volt (through theta_ddot, at rest)
            data.ctrl[ix.motor] = u
            mujoco.mj_forward(model, data)
            readings.append(data.sensordata.copy())
        self._per_volt = (readings[0] - readings[1]) / 2
        return model

    def rollouts(self, bike: BikeParameters, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States and sensor data of every window from the states ``z`` (windows x 3)."""
        key = (tuple(bike.to_dict().items()), z.tobytes())
        if key in self._cache:
            return self._cache[key]
        model = self._build(bike)
        ix = self._ix
        x0 = np.zeros((z.shape[0], 5))
        x0[:, 1 + ix.tilt_qpos] = z[:, 0]
        x0[:, 3 + ix.tilt_dof] = z[:, 1]
        x0[:, 3 + ix.wheel_dof] = z[:, 2]
        reps = z.shape[0] // self.size
        ctrl = np.tile(self.control, (reps, 1, 1))
        data = [mujoco.MjData(model)]
        state, sensor = rollout.rollout(model, data, x0, ctrl)
        if len(self._cache) >= 4:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = (state, sensor)
        return state, sensor

    def predict(
        self, bike: BikeParameters, z: np.ndarray, extra: dict[str, float]
    ) -> dict[str, np.ndarray]:
        """The readings the model predicts for every window at the compared samples
        (arrays windows x samples): ``gyro``, ``accel_y``, ``accel_z``, ``encoder`` [rad,
        offset not included], ``current`` (when logged)."""
        state, sensor = self.rollouts(bike, z)
        ix, m = self._ix, self._m
        reps = z.shape[0] // self.size
        f = m - 0.5 - extra["delay"] / self.dt
        j0 = np.clip(np.floor(f).astype(int), 0, state.shape[1] - 2)
        w = (f - j0)[None, :]
        u = np.tile(self._u, (reps, 1))
        jump = u[:, j0] - u[:, j0 + 1]  # row j0 + 1 read under u[j0 + 1], the reading under u[j0]

        def at(col: int) -> np.ndarray:
            s = sensor[:, :, col]
            return (1 - w) * s[:, j0] + w * (s[:, j0 + 1] + self._per_volt[col] * jump)

        out = {
            "gyro": at(ix.gyro) + extra["gyro_bias"],
            "accel_y": at(ix.accel + 1) + extra["accel_bias_y"],
            "accel_z": at(ix.accel + 2) + extra["accel_bias_z"],
            "encoder": state[:, m - 1, 1 + ix.wheel_qpos],
        }
        if self.use_current:
            speed = state[:, m - 1, 3 + ix.wheel_dof]
            out["current"] = (u[:, m] - bike.a * bike.Ke * speed) / bike.R
        return out

    def measured(self) -> dict[str, np.ndarray]:
        """The log's readings at the compared samples (windows x samples)."""
        at = self._idx[:, self._m]
        log = self.log
        out = {
            "gyro": log.gyro_x_rad_s[at],
            "accel_y": log.accel_y_m_s2[at],
            "accel_z": log.accel_z_m_s2[at],
            "encoder": log.wheel_angle_rad[at],
        }
        if self.use_current:
            assert log.current_a is not None
            out["current"] = log.current_a[at]
        return out

    def raw_residual(
        self, bike: BikeParameters, z: np.ndarray, extra: dict[str, float]
    ) -> np.ndarray:
        """Weighted residuals, (windows x reps) x (channels x samples), the encoder offset
        removed per window."""
        pred = self.predict(bike, z, extra)
        meas = self.measured()
        reps = z.shape[0] // self.size
        parts = []
        for name in pred:
            r = pred[name] - np.tile(meas[name], (reps, 1))
            if name == "encoder":
                r = r - r.mean(axis=1, keepdims=True)
            parts.append(r / self.sigma[name])
        return np.concatenate(parts, axis=1)

    def state_jacobian(self, bike: BikeParameters, extra: dict[str, float]) -> np.ndarray:
        """``dr/dz`` of every window at ``z0`` (windows x residuals x 3), forward differences
        in one batched rollout."""
        n = self.size
        zs = np.concatenate([self.z0] + [self.z0 + np.eye(3)[i] * _Z_STEP[i] for i in range(3)])
        r = self.raw_residual(bike, zs, extra).reshape(4, n, -1)
        return np.stack([(r[i + 1] - r[0]) / _Z_STEP[i] for i in range(3)], axis=2)

    def recentre(self, bike: BikeParameters, extra: dict[str, float], steps: int = 2) -> None:
        """Gauss-Newton steps on every window's state at these parameters; then ``J`` there."""
        for _ in range(steps):
            jz = self.state_jacobian(bike, extra)
            r = self.raw_residual(bike, self.z0, extra)
            dz = np.stack([np.linalg.lstsq(jz[i], -r[i], rcond=None)[0] for i in range(self.size)])
            self.z0 = self.z0 + dz
        self.jz = self.state_jacobian(bike, extra)
        self._pinv = np.stack([np.linalg.pinv(j) for j in self.jz])

    def residual(self, bike: BikeParameters, extra: dict[str, float]) -> np.ndarray:
        """The projected residual ``(I - J J^+) r(z0)`` of every window, one flat vector."""
        if self.jz is None:
            self.recentre(bike, extra)
        assert self.jz is not None
        r = self.raw_residual(bike, self.z0, extra)
        coef = np.einsum("wkr,wr->wk", self._pinv, r)
        if self.exact_states:  # one Gauss-Newton step on the states, replayed from there
            r = self.raw_residual(bike, self.z0 - coef, extra)
            coef = np.einsum("wkr,wr->wk", self._pinv, r)
        return (r - np.einsum("wrk,wk->wr", self.jz, coef)).ravel()

    def projected_basis(self, channel: str) -> np.ndarray:
        """The orthonormal basis of what the window states explain, restricted to one
        channel's block (windows x samples x 3), in the weighted residual's units."""
        assert self.jz is not None
        names = ["gyro", "accel_y", "accel_z", "encoder"] + (
            ["current"] if self.use_current else []
        )
        i, width = names.index(channel), self._m.size
        q = np.stack([np.linalg.qr(j)[0] for j in self.jz])
        return q[:, i * width : (i + 1) * width, :]

    def channel_residuals(
        self, bike: BikeParameters, extra: dict[str, float]
    ) -> dict[str, np.ndarray]:
        """The projected residuals by channel (windows x samples), unweighted (SI units)."""
        r = self.residual(bike, extra).reshape(self.size, -1)
        names = list(self.predict(bike, self.z0, extra))
        width = self._m.size
        out = {}
        for i, name in enumerate(names):
            out[name] = r[:, i * width : (i + 1) * width] * self.sigma[name]
        return out
