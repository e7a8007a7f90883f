"""The controller bank and the sensor bank of a batch: one array operation per sample each.

:func:`controller_bank` is the one discretised controller of a batch with each bicycle's state
and anti-windup (:class:`~sbtwb_sim.discrete.BatchController`), or a substitute implementation
of one bicycle seen as a batch of one. :class:`SensorBank` measures what the controller's inputs
name (``scenarios/README.md``, [sensor]): the true state with the ideal sensor; with the IMU
the complementary-filtered tilt, the gyro's rate and the encoder's online speed estimate (rows
of the bicycles that have one). It also applies the runs' sensor faults
(:mod:`sbtwb_sim.task.faults`: on the IMU's raw readings and the encoder's angle, or on the
ideal sensor's signals) and the readings' delay, jitter and missed samples
(:class:`~sbtwb_sim.sensors.ReadingPath`).

The sensor delay is every reading's age. The ideal sensor's signals are fresh (the state at
t_k) and are delayed whole. With the IMU the delay acts on the raw readings before the noise
and the filter: MuJoCo computes its sensors at the start of a physics step, so the IMU's raw
readings are already one physics step old and are delayed by the rest, ``max(d - dt, 0)``; the
encoder's angle (fresh) by d. With ``d >= dt`` the IMU's reading age is d whatever the physics
step.
"""

from __future__ import annotations

import math

import control
import numpy as np

from ..controllers import SIGNALS
from ..discrete import BatchController, ControllerImplementation, SingleAdapter, discretize
from ..errors import InputError
from ..physics.kind import strided
from ..sensors import ComplementaryImu, EncoderBank, ImuBank, Lag, ReadingPath
from ..task.faults import BatchFaults
from .plan import LoopPlan

__all__ = ["SensorBank", "controller_bank"]


def controller_bank(
    plan: LoopPlan,
    controller: control.StateSpace | None,
    implementation: ControllerImplementation | None,
) -> BatchController | SingleAdapter:
    """The batch's controllers, at rest, their inputs checked.

    Raises
    ------
    InputError
        An implementation for more than one bicycle, or an input that is not a signal.
    """
    if implementation is not None:
        if len(plan.bikes) != 1:
            raise InputError("an implementation runs one bicycle", key="implementation")
        bank: BatchController | SingleAdapter = SingleAdapter(implementation)
    else:
        discrete = discretize(controller, plan.rate_hz, plan.discretization)
        bank = BatchController(discrete, [b.anti_windup for b in plan.bikes])
    bank.reset()
    for signal in tuple(bank.inputs):
        if signal not in SIGNALS:
            raise InputError(
                f"unknown signal (known: {', '.join(SIGNALS)})", key="inputs", value=signal
            )
    return bank


class SensorBank:
    """The sensors of a batch (module docstring).

    Parameters
    ----------
    plan : LoopPlan
        The batch.
    inputs : tuple of str
        The controller's inputs, in order.
    wheel_qpos, wheel_dof : ndarray of int
        Every bicycle's flywheel joint: its ``qpos`` and dof addresses.

    Attributes
    ----------
    imu_rows : ndarray of int
        The bicycles with an IMU.
    any_imu : bool
        Some bicycle has one.
    """

    def __init__(
        self,
        plan: LoopPlan,
        inputs: tuple[str, ...],
        wheel_qpos: np.ndarray,
        wheel_dof: np.ndarray,
    ) -> None:
        period = plan.period_s
        imus = [
            ComplementaryImu(b.sensor, period, b.samples, b.seed) if b.imu else None
            for b in plan.bikes
        ]
        self.imu_rows = np.array([i for i, s in enumerate(imus) if s is not None], dtype=np.intp)
        self.any_imu = self.imu_rows.size > 0
        self._imu_all = self.imu_rows.size == len(imus)  # the IMUs' rows are all rows
        self._rows = strided(self.imu_rows)
        self.imus = ImuBank([imus[i] for i in self.imu_rows])  # type: ignore[misc]
        self.encoders = (
            EncoderBank([plan.bikes[i].sensor.encoder_ppr for i in self.imu_rows], period)
            if "wheel_speed" in inputs and self.any_imu  # no IMU rows: no encoder to read
            else None
        )
        self.inputs = inputs
        self._wheel_qpos = wheel_qpos[self.imu_rows]
        self._wheel_dof = wheel_dof
        self._faults(plan)

    def _faults(self, plan: LoopPlan) -> None:
        """The faults and the reading path (None when no bicycle has them)."""
        bikes = plan.bikes
        self.faults = faults = BatchFaults([b.faults for b in bikes], plan.samples)
        timed = any(any(b.timing) for b in bikes) or faults.any_missed
        self._imu_lag = self._encoder_lag = None
        delays = [0.0 if b.imu else b.timing[0] for b in bikes]  # the IMUs': on their readings
        imu_delays = np.array([bikes[i].timing[0] for i in self.imu_rows], dtype=float)
        if imu_delays.any():
            own = np.maximum(imu_delays - plan.physics_dt_s, 0.0)  # MuJoCo's are one step old
            if own.any():
                self._imu_lag = Lag(own / plan.period_s, 3)
            self._encoder_lag = Lag(imu_delays / plan.period_s, 1)
        self.path = (
            ReadingPath(
                delays,
                [b.timing[1] for b in bikes],
                [b.timing[2] for b in bikes],
                [b.seed for b in bikes],
                plan.samples,
                plan.period_s,
                len(self.inputs),
            )
            if timed
            else None
        )
        self.sensor_faults = faults.any_sensor
        self._ideal = np.array([not b.imu for b in bikes])
        self._ideal_held: tuple[np.ndarray, np.ndarray] | None = None
        self._imu_held: tuple[np.ndarray, ...] | None = None
        self._angle_held: np.ndarray | None = None
        self._speed_step = np.array(
            [2 * math.pi / (b.sensor.encoder_ppr * plan.period_s) for b in bikes]
        )
        ppr = np.array([bikes[i].sensor.encoder_ppr for i in self.imu_rows], dtype=float)
        self._count_angle = 2 * math.pi / ppr if ppr.size else ppr

    def ideal_faults(
        self, k: int, measured: np.ndarray, tilt_rate: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The ideal sensors' tilt and tilt rate at sample k under their faults (a dropout holds
        both, a spike adds to the rate); the IMUs' rows unchanged (their faults act on the raw
        readings)."""
        faults = self.faults
        hold = faults.imu_hold[k] & self._ideal
        if self._ideal_held is not None and hold.any():
            measured = np.where(hold, self._ideal_held[0], measured)
            tilt_rate = np.where(hold, self._ideal_held[1], tilt_rate)
        self._ideal_held = (measured, tilt_rate)
        if faults.any_gyro:
            tilt_rate = tilt_rate + np.where(self._ideal, faults.gyro_add[k], 0.0)
        return measured, tilt_rate

    def _imu_faults(
        self, k: int, readings: tuple[np.ndarray, np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The IMUs' raw readings at sample k under a dropout (held) and a gyro spike (the rate
        ``theta_dot = -omega_x`` gains the spike)."""
        faults, rows = self.faults, self.imu_rows
        hold = faults.imu_hold[k, rows]
        if self._imu_held is not None and hold.any():
            readings = tuple(  # type: ignore[assignment]
                np.where(hold, old, new) for old, new in zip(self._imu_held, readings, strict=True)
            )
        self._imu_held = tuple(np.array(r, dtype=float) for r in readings)
        if faults.any_gyro:
            readings = (readings[0] - faults.gyro_add[k, rows], readings[1], readings[2])
        return readings

    def _encoder_angle(self, k: int, angle: np.ndarray) -> np.ndarray:
        """The IMU rows' flywheel angles as the faulty encoder counts them: offset by a
        glitch's counts, held while stuck."""
        faults, rows = self.faults, self.imu_rows
        angle = angle + faults.encoder_offset[k, rows] * self._count_angle
        stuck = faults.encoder_hold[k, rows]
        if self._angle_held is not None and stuck.any():
            angle = np.where(stuck, self._angle_held, angle)
        self._angle_held = angle
        return angle

    def _ideal_speed(self, k: int, speed: np.ndarray) -> np.ndarray:
        """The ideal sensors' flywheel speed under encoder faults: 0 while stuck, a glitch's
        one-sample derivative at its sample."""
        faults = self.faults
        speed = speed + faults.glitch_step[k] * self._speed_step
        return np.where(faults.encoder_hold[k], 0.0, speed)

    def tilt(
        self,
        k: int,
        tilt: np.ndarray,
        readings: tuple[np.ndarray, np.ndarray, np.ndarray],
        running: np.ndarray,
        all_running: bool,
    ) -> np.ndarray:
        """The measured tilt at sample k [rad]: the IMUs' estimates from MuJoCo's gyro x and
        accelerometer y, z ``readings``, the true ``tilt`` elsewhere (and for finished runs)."""
        if self._imu_lag is not None:
            aged = self._imu_lag(k, np.column_stack(readings))
            readings = (aged[:, 0], aged[:, 1], aged[:, 2])
        if self.sensor_faults:
            readings = self._imu_faults(k, readings)
        estimate = self.imus.measure(k, *readings)
        if self._imu_all:
            return estimate if all_running else np.where(running, estimate, tilt)
        rows = self._rows
        measured = tilt.copy()
        measured[rows] = estimate if all_running else np.where(running[rows], estimate, tilt[rows])
        return measured

    def fill(
        self,
        Y: np.ndarray,
        k: int,
        measured_tilt: np.ndarray,
        tilt_rate: np.ndarray,
        qpos: np.ndarray,
        qvel: np.ndarray,
    ) -> None:
        """Fill Y (N x inputs) with the controller's measured signals at sample k.

        ``tilt_rate`` is the true theta_dot with the ideal sensor, the gyro reading (noise,
        bias, quantisation, as the filter saw it) with the IMU; ``wheel_speed`` the true phi_dot
        with the ideal sensor, the encoder's online estimate with the IMU. The rows of finished
        runs get values too; nothing reads them.
        """
        rows = self._rows
        for j, signal in enumerate(self.inputs):
            if signal == "tilt_error":
                Y[:, j] = -measured_tilt
            elif signal == "tilt":
                Y[:, j] = measured_tilt
            elif signal == "tilt_rate":
                Y[:, j] = tilt_rate
                if self.any_imu:
                    Y[rows, j] = self.imus.rate
            else:  # wheel_speed
                Y[:, j] = qvel[self._wheel_dof]
                if self.faults.any_encoder:
                    Y[:, j] = self._ideal_speed(k, Y[:, j])
                if self.encoders is not None:
                    angle = qpos[self._wheel_qpos]
                    if self._encoder_lag is not None:
                        angle = self._encoder_lag(k, angle[:, None])[:, 0]
                    if self.faults.any_encoder:
                        angle = self._encoder_angle(k, angle)
                    Y[rows, j] = self.encoders.measure(k, angle)
