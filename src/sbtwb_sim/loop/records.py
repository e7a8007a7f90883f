"""What the loop records at every sample, one column per bicycle.

theta and theta_dot as the loop read them, the flywheel's angle and speed, the command, the
measured tilt, the applied voltage and whether the bounds changed the held command; and, for
the body poses of recordings only, the whole model's ``qpos``; on a ride, the steer angle and
the lean reference.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Records"]


class Records:
    """The loop's records (module docstring), ``samples`` rows of ``size`` bicycles.

    Parameters
    ----------
    samples, size : int
        Rows (loop samples) and columns (bicycles).
    nq : int
        The model's ``qpos`` size.
    poses : bool
        Keep every sample's ``qpos`` (for the body poses).
    """

    def __init__(self, samples: int, size: int, nq: int, poses: bool) -> None:
        self.poses = poses
        self.qpos = np.zeros((samples if poses else 0, nq))
        self.tilt = np.zeros((samples, size))
        self.tilt_rate = np.zeros((samples, size))
        self.wheel_angle = np.zeros((samples, size))
        self.wheel_speed = np.zeros((samples, size))
        self.command = np.zeros((samples, size))
        self.measured_tilt = np.zeros((samples, size))
        self.applied = np.zeros((samples, size))
        self.clipped = np.zeros((samples, size), dtype=bool)
        self.steer = self.lean_ref = np.zeros((0, size))  # a ride's (keep_ride)

    def write(
        self,
        k: int,
        qpos: np.ndarray,
        tilt: np.ndarray,
        tilt_rate: np.ndarray,
        wheel_angle: np.ndarray,
        wheel_speed: np.ndarray,
        command: np.ndarray,
        measured_tilt: np.ndarray,
        applied: np.ndarray,
        held: np.ndarray,
    ) -> None:
        """Record sample ``k`` (``held`` the command the bounds clipped into ``applied``)."""
        if self.poses:
            self.qpos[k] = qpos
        self.tilt[k] = tilt
        self.tilt_rate[k] = tilt_rate
        self.wheel_angle[k] = wheel_angle
        self.wheel_speed[k] = wheel_speed
        self.command[k] = command
        self.measured_tilt[k] = measured_tilt
        self.applied[k] = applied
        self.clipped[k] = applied != held

    def keep_ride(self) -> None:
        """Also record a ride's steer angle and lean reference (:mod:`sbtwb_sim.loop.ride`)."""
        samples, size = self.tilt.shape
        self.steer, self.lean_ref = np.zeros((samples, size)), np.zeros((samples, size))

    def write_ride(self, k: int, steer: np.ndarray, lean_ref: np.ndarray) -> None:
        """Record sample ``k``'s steer angle [rad] and lean reference [rad]."""
        self.steer[k] = steer
        self.lean_ref[k] = lean_ref

    def ride_by_bicycle(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Per-bicycle rows (N, samples) of the steer angle and the lean reference, or None
        without a ride."""
        if self.steer.shape[0] == 0:
            return None
        return np.ascontiguousarray(self.steer.T), np.ascontiguousarray(self.lean_ref.T)

    def by_bicycle(self) -> tuple[np.ndarray, ...]:
        """Per-bicycle rows (N, samples): theta, theta_dot, phi, phi_dot, command, measured
        tilt, applied voltage, clipped.

        Transposed once, so that each run's records are contiguous; in blocks of 256 samples,
        which keeps the strided reads in cache.
        """
        out = []
        for column in (
            self.tilt,
            self.tilt_rate,
            self.wheel_angle,
            self.wheel_speed,
            self.command,
            self.measured_tilt,
            self.applied,
            self.clipped,
        ):
            rows = np.empty(column.shape[::-1], dtype=column.dtype)
            for k in range(0, column.shape[0], 256):
                rows[:, k : k + 256] = column[k : k + 256].T
            out.append(rows)
        return tuple(out)
