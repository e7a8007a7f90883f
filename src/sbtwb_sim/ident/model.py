"""The identification model: a log cut into short windows, each replayed in MuJoCo.

**Multiple shooting.** The bicycle is open-loop unstable (its upright pole is real and
positive), so a replay of a whole log under the logged voltage diverges within a second whatever
the parameters. The log is cut into windows of ``window_s``; each window is a MuJoCo rollout
under the logged voltage from its own initial state ``z = (theta, theta_dot, phi_dot)``, and the
encoder's offset. The states are unknowns of the fit beside the parameters
(:mod:`~sbtwb_sim.ident.solver` solves for both); the offset, a linear unknown, is eliminated
here (its weighted least-squares value). :meth:`Problem.prefetch` rolls out any number of
(bicycle, states) pairs in one batched call over the machine's cores.

**The encoder's weight.** A count is the flywheel angle rounded; while the flywheel moves a count
or more per sample the rounding error is close to white (``count / sqrt(12)``), while it creeps
the error is nearly the same over the ``n`` samples one count lasts, which then carry the
information of about one: each encoder sample is weighted by ``1 / sqrt(n)``, ``n`` from the
log's own flywheel speed.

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
import os
from dataclasses import dataclass, replace

import mujoco
import numpy as np
from mujoco import rollout

from ..physics.hinge import HingeModel
from ..plant import BikeParameters
from .logfile import Log

__all__ = [
    "DYNAMIC",
    "NAMES",
    "SCALES",
    "Problem",
    "Windows",
    "realise",
    "state_bases",
    "without_states",
]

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

_CACHED = 24  # rollouts (and compiled bicycles) kept
_THREADS = max(1, min(os.cpu_count() or 1, 8))  # rollout threads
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


def state_bases(jz: np.ndarray) -> np.ndarray:
    """An orthonormal basis of what each window's states explain (windows x residuals x 3),
    from their Jacobian ``jz`` (the same shape)."""
    return np.stack([np.linalg.qr(j)[0] for j in jz])


def without_states(bases: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``a`` (windows x residuals, or windows x residuals x columns) with the part each
    window's states explain removed (:func:`state_bases`)."""
    column = a.ndim == 2
    a3 = a[:, :, None] if column else a
    rest = a3 - np.einsum("wrk,wkp->wrp", bases, np.einsum("wrk,wrp->wkp", bases, a3))
    return rest[:, :, 0] if column else rest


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
        self.window_s = window_s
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
        self.encoder_weight = self._encoder_weights()
        self.jz: np.ndarray | None = None  # dr/dz of every window at the optimum (fit.identify)
        self._cache: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._models: dict[tuple, tuple[mujoco.MjModel, np.ndarray]] = {}
        self._ix = HingeModel().build([prior], [None])[1][0]

    def _encoder_speed(self) -> np.ndarray:
        """The flywheel speed at every sample from the encoder [rad/s], the difference over
        10 samples either side (fewer at the ends)."""
        ang = self.log.wheel_angle_rad
        k = np.arange(ang.size)
        hi, lo = np.minimum(k + 10, ang.size - 1), np.maximum(k - 10, 0)
        return (ang[hi] - ang[lo]) / ((hi - lo) * self.period)

    def _initial_guess(self) -> np.ndarray:
        """Window states from the readings (gyro rate, accelerometer tilt, encoder speed)."""
        log, s = self.log, self.windows.starts
        theta = np.arctan2(-log.accel_y_m_s2[s], log.accel_z_m_s2[s])
        rate = -log.gyro_x_rad_s[s]
        return np.column_stack([theta, rate, self._encoder_speed()[s]])

    def _encoder_weights(self) -> np.ndarray:
        """Each compared encoder sample's weight, ``1 / sqrt(n)`` with ``n`` the samples the
        count takes to move by one count at the log's flywheel speed (at least 1, at most a
        window): a slow flywheel's quantisation error is nearly the same over those ``n``
        samples, which then carry the information of about one (windows x samples)."""
        speed = np.abs(self._encoder_speed())
        count = 2 * math.pi / self.log.encoder_ppr
        samples = np.clip(count / np.maximum(speed * self.period, 1e-12), 1.0, self.windows.length)
        return 1.0 / np.sqrt(samples[self._idx[:, self._m]])

    @property
    def size(self) -> int:
        """The number of windows."""
        return int(self.windows.starts.size)

    def _build(self, bike: BikeParameters) -> tuple[mujoco.MjModel, np.ndarray]:
        """The compiled model of ``bike`` and its accelerometer reading per volt (cached)."""
        key = tuple(bike.to_dict().items())
        if key in self._models:
            return self._models[key]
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
        if len(self._models) >= _CACHED:
            self._models.pop(next(iter(self._models)))
        self._models[key] = (model, (readings[0] - readings[1]) / 2)
        return self._models[key]

    def prefetch(self, pairs: list[tuple[BikeParameters, np.ndarray]]) -> None:
        """Roll out every (bicycle, window states) pair not cached yet, in one batched call
        over the machine's cores."""
        todo = {}
        for bike, z in pairs:
            key = (tuple(bike.to_dict().items()), z.tobytes())
            if key not in self._cache and key not in todo:
                todo[key] = (bike, z)
        if not todo:
            return
        ix = self._ix
        models, x0 = [], []
        for bike, z in todo.values():
            model, _ = self._build(bike)
            models += [model] * z.shape[0]
            start = np.zeros((z.shape[0], 5))
            start[:, 1 + ix.tilt_qpos] = z[:, 0]
            start[:, 3 + ix.tilt_dof] = z[:, 1]
            start[:, 3 + ix.wheel_dof] = z[:, 2]
            x0.append(start)
        ctrl = np.tile(self.control, (len(todo), 1, 1))
        data = [mujoco.MjData(models[0]) for _ in range(_THREADS)]
        state, sensor = rollout.rollout(
            models, data, np.concatenate(x0), ctrl, persistent_pool=True
        )
        n = self.size
        for i, (key, (bike, _)) in enumerate(todo.items()):
            if len(self._cache) >= _CACHED:
                self._cache.pop(next(iter(self._cache)))
            block = slice(i * n, (i + 1) * n)
            self._cache[key] = (state[block], sensor[block], self._build(bike)[1])

    def rollouts(
        self, bike: BikeParameters, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States, sensor data of every window from the states ``z`` (windows x 3), and the
        accelerometer per volt."""
        self.prefetch([(bike, z)])
        return self._cache[(tuple(bike.to_dict().items()), z.tobytes())]

    def predict(
        self, bike: BikeParameters, z: np.ndarray, extra: dict[str, float]
    ) -> dict[str, np.ndarray]:
        """The readings the model predicts for every window at the compared samples
        (arrays windows x samples): ``gyro``, ``accel_y``, ``accel_z``, ``encoder`` [rad,
        offset not included], ``current`` (when logged)."""
        state, sensor, per_volt = self.rollouts(bike, z)
        ix, m = self._ix, self._m
        f = m - 0.5 - extra["delay"] / self.dt
        j0 = np.clip(np.floor(f).astype(int), 0, state.shape[1] - 2)
        w = (f - j0)[None, :]
        u = self._u
        jump = u[:, j0] - u[:, j0 + 1]  # row j0 + 1 read under u[j0 + 1], the reading under u[j0]

        def at(col: int) -> np.ndarray:
            s = sensor[:, :, col]
            return (1 - w) * s[:, j0] + w * (s[:, j0 + 1] + per_volt[col] * jump)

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
        parts = []
        for name in pred:
            r = pred[name] - meas[name]
            if name == "encoder":  # the offset at its weighted least-squares value
                w2 = self.encoder_weight**2
                r = r - np.sum(w2 * r, axis=1, keepdims=True) / np.sum(w2, axis=1, keepdims=True)
                r = r * self.encoder_weight
            parts.append(r / self.sigma[name])
        return np.concatenate(parts, axis=1)

    @staticmethod
    def moved_states(z: np.ndarray) -> list[np.ndarray]:
        """The window states with one component moved by its finite-difference step."""
        return [z + np.eye(3)[i] * _Z_STEP[i] for i in range(3)]

    def state_jacobian(
        self, bike: BikeParameters, extra: dict[str, float], z: np.ndarray | None = None
    ) -> np.ndarray:
        """``dr/dz`` of every window at the states ``z`` (``z0`` by default), windows x
        residuals x 3, forward differences in one batched rollout."""
        z = self.z0 if z is None else z
        moved = self.moved_states(z)
        self.prefetch([(bike, z)] + [(bike, m) for m in moved])
        r0 = self.raw_residual(bike, z, extra)
        return np.stack(
            [(self.raw_residual(bike, m, extra) - r0) / _Z_STEP[i] for i, m in enumerate(moved)],
            axis=2,
        )

    def recentre(self, bike: BikeParameters, extra: dict[str, float], steps: int = 2) -> None:
        """Gauss-Newton steps on every window's state at these parameters (a starting point
        for the fit, which then moves the states with the parameters)."""
        for _ in range(steps):
            jz = self.state_jacobian(bike, extra)
            r = self.raw_residual(bike, self.z0, extra)
            dz = np.stack([np.linalg.lstsq(jz[i], -r[i], rcond=None)[0] for i in range(self.size)])
            self.z0 = self.z0 + dz

    def projected_cost(self, bike: BikeParameters, extra: dict[str, float]) -> float:
        """The weighted cost at the window states ``z0`` moved to their linear optimum (one
        Gauss-Newton step on each window's states)."""
        jz = self.state_jacobian(bike, extra)
        rest = without_states(state_bases(jz), self.raw_residual(bike, self.z0, extra))
        return float(np.sum(rest * rest))

    def projected_basis(self, channel: str) -> np.ndarray:
        """The orthonormal basis of what the window states explain, restricted to one
        channel's block (windows x samples x 3), in the weighted residual's units."""
        assert self.jz is not None
        names = ["gyro", "accel_y", "accel_z", "encoder"] + (
            ["current"] if self.use_current else []
        )
        i, width = names.index(channel), self._m.size
        return state_bases(self.jz)[:, i * width : (i + 1) * width, :]

    def channel_residuals(
        self, bike: BikeParameters, extra: dict[str, float]
    ) -> dict[str, np.ndarray]:
        """The residuals by channel at the window states ``z0`` (windows x samples),
        unweighted (SI units)."""
        r = self.raw_residual(bike, self.z0, extra)
        names = list(self.predict(bike, self.z0, extra))
        width = self._m.size
        out = {}
        for i, name in enumerate(names):
            out[name] = r[:, i * width : (i + 1) * width] * self.sigma[name]
        out["encoder"] = out["encoder"] / self.encoder_weight
        return out
