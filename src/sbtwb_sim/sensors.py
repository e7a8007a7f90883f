"""Sensor models: the ideal tilt, the MPU-6050 with a complementary filter, the flywheel encoder.

Sign conventions of the model (:mod:`sbtwb_sim.physics.hinge`): the IMU site's axes are the frame's,
the tilt hinge turns about ``-x``. Tilted by theta at rest, the accelerometer reads the specific
force ``(0, -g sin theta, g cos theta)`` and the gyro ``(-theta_dot, 0, 0)``. So

- accelerometer tilt: ``theta_acc = atan2(-a_y, a_z)`` (exact at rest; while the frame
  accelerates it also sees ``r theta_ddot`` along y, r = the IMU's height, hence the filter);
- gyro rate: ``theta_dot_gyro = -omega_x``.

The complementary filter at the loop period T with time constant tau::

    theta_hat[k] = alpha (theta_hat[k-1] + T theta_dot_gyro[k]) + (1 - alpha) theta_acc[k],
    alpha = tau / (tau + T)

**Initial estimate** ``theta_hat[-1]``: the mean accelerometer tilt of a start-up calibration,
:data:`STARTUP_SAMPLES` readings (100, i.e. 0.1 s at 1 kHz) taken while the bike is held still
before its release at t = 0, each with its own noise and quantisation. The held bike's specific
force is taken as the first sample's (so it includes the small ``r theta_ddot`` of the release);
the noise of the start is then ``accel_noise / (g sqrt(100))`` (~0.023 deg with the defaults)
instead of a single reading's ~0.23 deg. With no noise it is the quantised accelerometer tilt.

MPU-6050-like readings: white noise of the configured standard deviation per sample, a constant
gyro bias, and the chip's quantisation at its most sensitive ranges (gyro +-250 deg/s: 131 LSB per
deg/s; accelerometer +-2 g: 16384 LSB per g).

**Noise streams**: one child of ``numpy.random.SeedSequence(seed)`` per channel, in the order of
:data:`NOISE_CHANNELS` (``SeedSequence(seed).spawn(len(NOISE_CHANNELS))``): the gyro (one normal
per sample), the accelerometer (three per sample, x y z) and the start-up calibration. Sample k of
a channel is the k-th draw of its own generator, so a run's first second is the same whatever its
duration, and changing one channel's settings leaves the others' draws alone. (The draws for the
run's samples are made up front, which is the same stream; new channels go at the end of the
tuple so that existing streams do not move.)

The encoder counts ``round(phi ppr / 2 pi)`` (``ppr`` counts per revolution of the flywheel
joint, no quadrature multiplication) and estimates the speed from the count difference over a
sliding window (:data:`ENCODER_WINDOW_S`), the usual M-method. :class:`EncoderSpeedEstimator`
does this online, one sample at a time, for controllers that take the ``wheel_speed`` signal;
:func:`encoder_speed` is the same estimate over a whole recorded run (they agree exactly).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

__all__ = [
    "ACCEL_LSB_M_S2",
    "ENCODER_WINDOW_S",
    "GYRO_LSB_RAD_S",
    "NOISE_CHANNELS",
    "STARTUP_SAMPLES",
    "ComplementaryImu",
    "EncoderBank",
    "EncoderSpeedEstimator",
    "ImuBank",
    "ImuSettings",
    "Lag",
    "ReadingPath",
    "accel_tilt",
    "channel_rng",
    "encoder_counts",
    "encoder_speed",
]

GYRO_LSB_RAD_S = math.radians(1.0 / 131.0)
"""MPU-6050 gyro resolution at +-250 deg/s [rad/s]."""

ACCEL_LSB_M_S2 = 9.80665 / 16384.0
"""MPU-6050 accelerometer resolution at +-2 g [m/s^2]."""

_GYRO_PER_LSB = 1.0 / GYRO_LSB_RAD_S
_ACCEL_PER_LSB = 1.0 / ACCEL_LSB_M_S2

NOISE_CHANNELS = ("gyro", "accelerometer", "startup", "jitter", "missed")
"""The noise channels, in the order of their child ``SeedSequence``: the IMU's three, then the
loop's sample-time jitter and its missed samples (:class:`ReadingPath`)."""

STARTUP_SAMPLES = 100
"""Accelerometer readings averaged for the filter's initial estimate (start-up calibration)."""

ENCODER_WINDOW_S = 0.02
"""Window of the encoder's speed estimate [s] (one count in 20 ms = 3.1 rad/s at 100 PPR)."""


class ImuSettings(Protocol):
    """What the IMU model reads of a sensor configuration (a ``SensorConfig``)."""

    @property
    def gyro_noise_rad_s(self) -> float:
        """The gyro's white noise, standard deviation per sample [rad/s]."""

    @property
    def gyro_bias_rad_s(self) -> float:
        """The gyro's constant bias [rad/s]."""

    @property
    def accel_noise_m_s2(self) -> float:
        """The accelerometer's white noise, standard deviation per sample and axis [m/s^2]."""

    @property
    def filter_time_constant_s(self) -> float:
        """The complementary filter's time constant tau [s]."""


def accel_tilt(a_y: float | np.ndarray, a_z: float | np.ndarray) -> float | np.ndarray:
    """Tilt from the accelerometer's y and z specific force [rad] (see the module docstring)."""
    return np.arctan2(-np.asarray(a_y), np.asarray(a_z))


class ComplementaryImu:
    """The MPU-6050 and its complementary filter, one call per loop sample.

    Parameters
    ----------
    config : ImuSettings
        Noise, bias and the filter's time constant (a ``SensorConfig``).
    period_s : float
        The loop period T [s].
    n_samples : int
        How many samples the run can take (the noise is drawn for all of them).
    seed : int
        Root of the noise streams (module docstring: one child ``SeedSequence`` per channel).
    """

    def __init__(self, config: ImuSettings, period_s: float, n_samples: int, seed: int) -> None:
        gyro, accel, startup = (
            np.random.default_rng(child)
            for child in np.random.SeedSequence(seed).spawn(len(NOISE_CHANNELS))[:3]
        )
        self.period_s = float(period_s)
        self.alpha = config.filter_time_constant_s / (config.filter_time_constant_s + period_s)
        self.gyro_bias = float(config.gyro_bias_rad_s)
        # Always draw (a zero deviation gives zeros), so the stream does not depend on the settings.
        self.gyro_noise = gyro.standard_normal(n_samples) * config.gyro_noise_rad_s
        self.accel_noise = accel.standard_normal((n_samples, 3)) * config.accel_noise_m_s2
        self.startup_noise = startup.standard_normal((STARTUP_SAMPLES, 3)) * config.accel_noise_m_s2
        self._bank: ImuBank | None = None  # made on the first measure (a batch uses its own)

    def _own_bank(self) -> ImuBank:
        if self._bank is None:
            self._bank = ImuBank([self])
        return self._bank

    @property
    def estimate(self) -> float:
        """The filter's estimate theta_hat [rad] after the last sample (0 before the first)."""
        return float(self._bank.estimate[0]) if self._bank is not None else 0.0

    @property
    def rate(self) -> float:
        """The last gyro reading theta_dot [rad/s], ``tilt_rate`` (0 before the first)."""
        return float(self._bank.rate[0]) if self._bank is not None else 0.0

    def reset(self) -> None:
        """Forget the filter state (the next call re-initialises from the start-up calibration)."""
        if self._bank is not None:
            self._bank.reset()

    def initial_estimate(self, a_y: float, a_z: float) -> float:
        """``theta_hat[-1]``: the mean tilt of :data:`STARTUP_SAMPLES` noisy, quantised readings
        of the specific force ``(a_y, a_z)`` [m/s^2] (the bike held still before t = 0) [rad]."""
        ay = np.rint((a_y + self.startup_noise[:, 1]) * _ACCEL_PER_LSB) * ACCEL_LSB_M_S2
        az = np.rint((a_z + self.startup_noise[:, 2]) * _ACCEL_PER_LSB) * ACCEL_LSB_M_S2
        return float(np.mean(np.arctan2(-ay, az)))

    def measure(self, k: int, omega_x: float, a_y: float, a_z: float) -> float:
        """The filtered tilt at sample k [rad] from MuJoCo's gyro x and accelerometer y, z.

        The arithmetic is :class:`ImuBank`'s (a bank of this one IMU), so a single sensor and a
        batch's give the same numbers.

        Parameters
        ----------
        k : int
            Sample index (selects the pre-drawn noise).
        omega_x : float
            Gyro reading about the site's x axis [rad/s] (noise-free, from MuJoCo).
        a_y, a_z : float
            Accelerometer readings [m/s^2] (noise-free, from MuJoCo).
        """
        bank = self._own_bank()
        return float(bank.measure(k, np.array([omega_x]), np.array([a_y]), np.array([a_z]))[0])


class ImuBank:
    """N complementary-filtered IMUs (:class:`ComplementaryImu`), one array operation per sample.

    Each keeps its own pre-drawn noise streams, filter constant and state; sample ``k`` of every
    IMU is computed elementwise (``numpy.rint`` and ``numpy.arctan2``, whose results do not depend
    on the array's length), so an IMU's readings are the same in a bank of any size.

    Parameters
    ----------
    imus : sequence of ComplementaryImu
        The sensors (their noise drawn for their own number of samples; a bank covers the
        longest, sample ``k`` of a shorter one must not be asked for).
    """

    def __init__(self, imus: list[ComplementaryImu]) -> None:
        self.imus = list(imus)
        size = len(self.imus)
        n = max((len(i.gyro_noise) for i in self.imus), default=0)
        gb, ayn, azn = (np.zeros((size, n)) for _ in range(3))  # filled row by row (fast)
        for j, imu in enumerate(self.imus):
            m = len(imu.gyro_noise)
            gb[j, :m] = imu.gyro_noise + imu.gyro_bias
            ayn[j, :m] = imu.accel_noise[:, 1]
            azn[j, :m] = imu.accel_noise[:, 2]
        # sample-major, so that sample k of every IMU is one contiguous row
        self._gb, self._ayn, self._azn = (np.ascontiguousarray(a.T) for a in (gb, ayn, azn))
        self._alpha = np.array([i.alpha for i in self.imus])
        self._beta = 1.0 - self._alpha
        self._period = np.array([i.period_s for i in self.imus])
        self.estimate = np.zeros(size)
        self.rate = np.zeros(size)  # the last gyro readings theta_dot [rad/s] ("tilt_rate")
        self.started = np.zeros(size, dtype=bool)
        self._all_started = size == 0

    def reset(self) -> None:
        """Forget every filter's state (the next sample re-initialises from the calibration)."""
        self.estimate = np.zeros(self.started.size)
        self.started[:] = False
        self._all_started = self.started.size == 0

    def measure(self, k: int, omega_x: np.ndarray, a_y: np.ndarray, a_z: np.ndarray) -> np.ndarray:
        """The filtered tilts at sample k [rad] (one per IMU) from the gyro x and accelerometer
        y, z readings of MuJoCo [rad/s, m/s^2] (noise-free arrays, one entry per IMU)."""
        # the same operations as written out, in place (fewer temporaries per sample)
        rate = np.add(omega_x, self._gb[k])
        rate *= _GYRO_PER_LSB
        np.rint(rate, out=rate)
        rate *= -GYRO_LSB_RAD_S
        ay = np.add(a_y, self._ayn[k])
        ay *= _ACCEL_PER_LSB
        np.rint(ay, out=ay)
        ay *= ACCEL_LSB_M_S2
        az = np.add(a_z, self._azn[k])
        az *= _ACCEL_PER_LSB
        np.rint(az, out=az)
        az *= ACCEL_LSB_M_S2
        np.negative(ay, out=ay)
        theta_acc = np.arctan2(ay, az)
        if not self._all_started:
            for j in np.flatnonzero(~self.started):
                self.estimate[j] = self.imus[j].initial_estimate(float(a_y[j]), float(a_z[j]))
            self.started[:] = True
            self._all_started = True
        est = self._period * rate
        est += self.estimate
        est *= self._alpha
        theta_acc *= self._beta
        est += theta_acc
        self.estimate = est
        self.rate = rate
        return est


def encoder_counts(angle_rad: np.ndarray, ppr: int) -> np.ndarray:
    """Encoder counts ``round(phi ppr / 2 pi)`` of the flywheel angles phi [rad] (int64).

    Rounding (not flooring) puts the rest position phi = 0 in the middle of a count, as a real
    encoder's arbitrary mounting would, rather than on an edge where a tiny wobble flips it.
    """
    return np.rint(np.asarray(angle_rad, dtype=float) * (ppr / (2 * math.pi))).astype(np.int64)


def encoder_speed(
    counts: np.ndarray, ppr: int, period_s: float, window_s: float = ENCODER_WINDOW_S
) -> np.ndarray:
    """Speed estimate [rad/s] from counts sampled every ``period_s``: difference over a window.

    At sample k the estimate is ``(c[k] - c[k - W]) 2 pi / (ppr W T)`` with ``W = round(window /
    T)`` samples. Before t = 0 the flywheel was at rest, so ``c[k - W] = c[0]`` for ``k < W``.
    """
    c = np.asarray(counts, dtype=float)
    w = max(1, round(window_s / period_s))
    back = np.maximum(np.arange(c.size) - w, 0)
    return (c - c[back]) * (2 * math.pi / (ppr * w * period_s)) if c.size else np.zeros(0)


class EncoderSpeedEstimator:
    """The encoder's online speed estimate: the count difference over a sliding window.

    At sample k (time k T) the encoder reads ``c[k] = round(phi[k] ppr / 2 pi)`` and the estimate
    is ``(c[k] - c[k - W]) 2 pi / (ppr W T)``, ``W = max(1, round(window_s / T))`` samples; before
    t = 0 the flywheel was at rest, so ``c[k - W] = c[0]`` for ``k < W``. Resolution: one count
    per window, ``2 pi / (ppr W T)`` (3.14 rad/s at 100 PPR, 20 ms); lag: about half a window
    (10 ms) for a steadily changing speed. This is exactly :func:`encoder_speed`, computed as the
    samples arrive.

    Parameters
    ----------
    ppr : int
        Counts per revolution of the flywheel.
    period_s : float
        The loop period T [s].
    window_s : float
        The window [s] (default :data:`ENCODER_WINDOW_S`).
    """

    def __init__(self, ppr: int, period_s: float, window_s: float = ENCODER_WINDOW_S) -> None:
        self.ppr = int(ppr)
        self._bank = EncoderBank([self.ppr], period_s, window_s)
        self.window = self._bank.window
        self._k = 0

    def reset(self) -> None:
        """Forget the history (the next sample is t = 0)."""
        self._k = 0

    def measure(self, angle_rad: float) -> float:
        """The speed estimate [rad/s] at this sample from the flywheel angle phi [rad]
        (:class:`EncoderBank`'s arithmetic, a bank of one)."""
        speed = float(self._bank.measure(self._k, np.array([float(angle_rad)]))[0])
        self._k += 1
        return speed


class EncoderBank:
    """N encoders' online speed estimates (:class:`EncoderSpeedEstimator`), one array operation
    per sample.

    The bicycles of a batch share the loop period (so the window ``W``); each has its own
    counts per revolution. Sample ``k`` is the ``k``-th of every run (they start together).

    Parameters
    ----------
    ppr : sequence of int
        Counts per revolution of each flywheel.
    period_s : float
        The loop period T [s].
    window_s : float
        The window [s] (default :data:`ENCODER_WINDOW_S`).
    """

    def __init__(self, ppr: list[int], period_s: float, window_s: float = ENCODER_WINDOW_S) -> None:
        self.ppr = np.array([int(p) for p in ppr])
        self.window = max(1, round(window_s / period_s))
        self._per_count = 2 * math.pi / (self.ppr * self.window * period_s)
        self._to_counts = self.ppr / (2 * math.pi)
        self._ring = np.zeros((self.window, self.ppr.size))

    def measure(self, k: int, angle_rad: np.ndarray) -> np.ndarray:
        """The speed estimates [rad/s] at sample k from the flywheel angles phi [rad]."""
        c = np.rint(angle_rad * self._to_counts)
        j = k % self.window
        if k == 0:
            self._ring[:] = c
        old = self._ring[j].copy()
        self._ring[j] = c
        return (c - old) * self._per_count


def channel_rng(seed: int, channel: str) -> np.random.Generator:
    """The generator of one noise channel of :data:`NOISE_CHANNELS` for a run's seed."""
    return np.random.default_rng(
        np.random.SeedSequence(seed).spawn(len(NOISE_CHANNELS))[NOISE_CHANNELS.index(channel)]
    )


class ReadingPath:
    """The readings' way to the controller: their age (delay and jitter) and missed samples.

    Every bicycle of a batch has its own delay d [s], jitter J [s] and missed-sample rate p. At
    sample k the controller gets the readings of time ``t_k - a_k``, ``a_k = d + J u_k`` with
    ``u_k`` uniform in [0, 1) (the ``jitter`` channel of the run's seed): with ``a_k = (m + f) T``
    (m whole samples, f in [0, 1)) the linear interpolation ``(1 - f) y[k - m] + f y[k - m - 1]``
    of the recorded readings, ``y[j] = y[0]`` before the start (the bike held still). A sample is
    missed with probability p (the ``missed`` channel: ``v_k < p``, ``v_k`` uniform) or when a
    fault says so; the controller then gets what it got at the sample before.

    Parameters
    ----------
    delay_s, jitter_s, missed_rate : sequence of float
        Per bicycle.
    seeds : sequence of int
        The runs' seeds.
    samples : int
        The batch's samples.
    period_s : float
        The loop period T [s].
    width : int
        The readings per sample (the controller's inputs).
    """

    def __init__(
        self,
        delay_s: Sequence[float],
        jitter_s: Sequence[float],
        missed_rate: Sequence[float],
        seeds: Sequence[int],
        samples: int,
        period_s: float,
        width: int,
    ) -> None:
        size = len(seeds)
        age = np.zeros((samples, size))
        self.missed = np.zeros((samples, size), dtype=bool)
        for i, (d, j, p, seed) in enumerate(
            zip(delay_s, jitter_s, missed_rate, seeds, strict=True)
        ):
            age[:, i] = d
            if j:
                age[:, i] += j * channel_rng(seed, "jitter").random(samples)
            if p:
                self.missed[:, i] = channel_rng(seed, "missed").random(samples) < p
        age /= period_s
        self._whole = np.floor(age).astype(np.intp)
        self._frac = age - self._whole
        self._aged = np.array([bool(d or j) for d, j in zip(delay_s, jitter_s, strict=True)])
        depth = int(self._whole.max(initial=0)) + 2
        self._ring = np.zeros((depth, size, width))
        self._cols = np.arange(size)
        self._last = np.zeros((size, width))

    def __call__(self, k: int, readings: np.ndarray, missed: np.ndarray | None = None) -> None:
        """Replace ``readings`` (N x inputs, sample k) in place by what the controller gets;
        ``missed`` (N,) adds the samples a fault loses."""
        ring, depth = self._ring, self._ring.shape[0]
        if k == 0:
            ring[:] = readings
        ring[k % depth] = readings
        if self._aged.any():
            m = self._whole[k]
            f = self._frac[k][:, None]
            newer = ring[np.maximum(k - m, 0) % depth, self._cols]
            older = ring[np.maximum(k - m - 1, 0) % depth, self._cols]
            aged = (1.0 - f) * newer + f * older
            readings[self._aged] = aged[self._aged]
        lost = self.missed[k] if missed is None else self.missed[k] | missed
        if k > 0 and lost.any():
            readings[lost] = self._last[lost]
        self._last[:] = readings


class Lag:
    """Readings of N sensors delayed by a fixed age each, as :class:`ReadingPath` delays them.

    At sample k the output is the reading of time ``t_k - a``: with ``a = (m + f) T`` the linear
    interpolation ``(1 - f) x[k - m] + f x[k - m - 1]``, ``x[j] = x[0]`` before the start.

    Parameters
    ----------
    age_samples : ndarray, shape (N,)
        Each sensor's age in loop periods (``a / T``, >= 0).
    width : int
        Readings per sensor and sample.
    """

    def __init__(self, age_samples: np.ndarray, width: int) -> None:
        age = np.asarray(age_samples, dtype=float)
        self._whole = np.floor(age).astype(np.intp)
        self._frac = (age - self._whole)[:, None]
        self._aged = age > 0.0
        self._all_aged = bool(self._aged.all())
        self._whole_only = not self._frac.any()  # whole samples: no interpolation
        self._ring = np.zeros((int(self._whole.max(initial=0)) + 2, age.size, width))
        self._cols = np.arange(age.size)

    def __call__(self, k: int, readings: np.ndarray) -> np.ndarray:
        """The delayed readings (N x width) at sample k from this sample's (N x width)."""
        ring, depth = self._ring, self._ring.shape[0]
        if k == 0:
            ring[:] = readings
        ring[k % depth] = readings
        aged = ring[np.maximum(k - self._whole, 0) % depth, self._cols]
        if not self._whole_only:
            older = ring[np.maximum(k - self._whole - 1, 0) % depth, self._cols]
            aged = (1.0 - self._frac) * aged + self._frac * older
        return aged if self._all_aged else np.where(self._aged[:, None], aged, readings)
