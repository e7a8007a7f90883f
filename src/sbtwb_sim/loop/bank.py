"""The controller bank and the sensor bank of a batch: one array operation per sample each.

:func:`controller_bank` is the one discretised controller of a batch with each bicycle's state
and anti-windup (:class:`~sbtwb_sim.discrete.BatchController`), or a substitute implementation
of one bicycle seen as a batch of one. :class:`SensorBank` measures what the controller's inputs
name (``scenarios/README.md``, [sensor]): the true state with the ideal sensor; with the IMU
the complementary-filtered tilt, the gyro's rate and the encoder's online speed estimate (rows
of the bicycles that have one).
"""

from __future__ import annotations

import control
import numpy as np

from ..controllers import SIGNALS
from ..discrete import BatchController, ControllerImplementation, SingleAdapter, discretize
from ..errors import InputError
from ..physics.kind import strided
from ..sensors import ComplementaryImu, EncoderBank, ImuBank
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
                if self.encoders is not None:
                    Y[rows, j] = self.encoders.measure(k, qpos[self._wheel_qpos])
