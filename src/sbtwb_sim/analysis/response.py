"""The paper's test: the closed loop released from an initial tilt, and its metrics.

The response is the exact solution of the linear closed loop, ``x(t_k) = expm(A dt)^k x0``
(:func:`scipy.linalg.expm`, fixed step), with ``x0`` = the initial tilt on the plant's theta
state, the controller at rest (zero state) and the reference ``w = 0``. No transfer-function
polynomials are involved.

Metric definitions (``theta0`` is the initial tilt, the final value of a stable loop is 0):

``peak_abs_tilt_rad``
    ``max |theta(t)|`` over the window, ``t = 0`` included (so at least ``|theta0|``).
``overshoot``
    The largest excursion of theta past its final value 0 to the side opposite to ``theta0``,
    as a fraction of ``|theta0|``: ``max(0, -min(theta(t) sign(theta0))) / |theta0|``. 0 when
    the response never crosses zero.
``oscillations``
    The number of crossings of the final value 0 after which theta leaves the 2 % band again:
    a sign change of theta followed, before the next sign change, by ``|theta| > 0.02 |theta0|``.
    Crossings inside the noise of the settled tail are not counted. ``zero_crossings`` (every
    sign change) and ``extrema`` (local extrema of ``|theta| > 0.02 |theta0|``, ``t > 0``) are
    reported too, so any other convention can be read off.
``settling_time_s``
    The 2 % settling time: the first time after which ``|theta| <= 0.02 |theta0|`` for the rest
    of the window. ``None`` when the last sample is outside the band (not settled in the window).
``peak_abs_voltage_v``
    ``max |U(t)|``; it includes ``t = 0``, where ``U = -D_R theta0`` (the controller's
    feed-through acts at once).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg

from ..errors import InputError
from .feedback import closed_loop

__all__ = ["SETTLING_BAND", "Response", "initial_state", "initial_tilt_response", "tilt_metrics"]

SETTLING_BAND = 0.02
"""The settling band, a fraction of ``|theta0|`` (2 %)."""


@dataclass
class Response:
    """The closed loop's response to an initial tilt, with its metrics.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Sample times [s], ``0, dt, ..., duration``.
    tilt_rad : ndarray, shape (N,)
        theta(t) [rad].
    voltage_v : ndarray, shape (N,)
        The controller's output U(t) [V] (no saturation: the paper's simulations have none).
    plant_states : ndarray, shape (N, n_plant)
        The plant's states (for the default plant ``[theta, theta_dot, phi_dot]``, SI units).
    theta0_rad : float
        The initial tilt [rad].
    peak_abs_tilt_rad, overshoot, oscillations, zero_crossings, extrema, settling_time_s,
    peak_abs_voltage_v, final_abs_tilt_rad, final_voltage_v
        The metrics, defined in the module docstring; ``final_*`` are the last samples.
    """

    time_s: np.ndarray = field(repr=False)
    tilt_rad: np.ndarray = field(repr=False)
    voltage_v: np.ndarray = field(repr=False)
    plant_states: np.ndarray = field(repr=False)
    theta0_rad: float
    peak_abs_tilt_rad: float
    overshoot: float
    oscillations: int
    zero_crossings: int
    extrema: int
    settling_time_s: float | None
    peak_abs_voltage_v: float
    final_abs_tilt_rad: float
    final_voltage_v: float

    def metrics(self) -> dict[str, float | int | None]:
        """The scalar metrics as a plain dict (for JSON and tables)."""
        return {
            "theta0_rad": self.theta0_rad,
            "peak_abs_tilt_rad": self.peak_abs_tilt_rad,
            "overshoot": self.overshoot,
            "oscillations": self.oscillations,
            "zero_crossings": self.zero_crossings,
            "extrema": self.extrema,
            "settling_time_s": self.settling_time_s,
            "peak_abs_voltage_v": self.peak_abs_voltage_v,
            "final_abs_tilt_rad": self.final_abs_tilt_rad,
            "final_voltage_v": self.final_voltage_v,
        }


def initial_state(plant: control.StateSpace, theta0_rad: float) -> np.ndarray:
    """The plant state holding an initial tilt: the ``theta`` state if the plant names one.

    Otherwise the least-norm state whose output is ``theta0`` (``pinv(C) theta0``).
    """
    labels = list(plant.state_labels)
    x0 = np.zeros(plant.nstates)
    if "theta" in labels:
        x0[labels.index("theta")] = theta0_rad
    else:
        x0 = (np.linalg.pinv(np.asarray(plant.C, dtype=float)) * theta0_rad).ravel()
    return x0


def tilt_metrics(
    time_s: np.ndarray, tilt_rad: np.ndarray, theta0_rad: float, band: float = SETTLING_BAND
) -> dict[str, float | int | None]:
    """The tilt metrics of the module docstring for a sampled theta(t) starting at ``theta0``."""
    t = np.asarray(time_s, dtype=float)
    y = np.asarray(tilt_rad, dtype=float)
    if not math.isfinite(theta0_rad) or theta0_rad == 0.0:
        raise InputError(
            "the initial tilt must be finite and non-zero", key="theta0_rad", value=theta0_rad
        )
    scale = abs(theta0_rad)
    limit = band * scale
    finite = np.all(np.isfinite(y))
    peak = float(np.max(np.abs(y))) if finite else math.inf
    signed = y * math.copysign(1.0, theta0_rad)
    overshoot = max(0.0, -float(np.min(signed))) / scale if finite else math.inf

    sign = np.sign(y)
    # carry the previous sign through exact zeros so a touch of zero is not two crossings
    for k in range(1, sign.size):
        if sign[k] == 0:
            sign[k] = sign[k - 1]
    crossings = np.flatnonzero(sign[1:] * sign[:-1] < 0) + 1
    outside = np.abs(y) > limit
    oscillations = 0
    for i, k in enumerate(crossings):
        stop = crossings[i + 1] if i + 1 < crossings.size else y.size
        if np.any(outside[k:stop]):
            oscillations += 1
    interior = np.abs(y[1:-1])
    is_ext = (
        ((interior >= np.abs(y[:-2])) & (interior > np.abs(y[2:])) & (interior > limit))
        if y.size > 2
        else np.zeros(0, dtype=bool)
    )
    # a local extremum of |theta| between two zero crossings is one extremum of theta
    extrema = int(np.count_nonzero(is_ext))

    settling: float | None
    if not finite or outside[-1]:
        settling = None
    else:
        idx = np.flatnonzero(outside)
        settling = 0.0 if idx.size == 0 else float(t[min(idx[-1] + 1, t.size - 1)])
    return {
        "peak_abs_tilt_rad": peak,
        "overshoot": overshoot,
        "oscillations": int(oscillations),
        "zero_crossings": int(crossings.size),
        "extrema": extrema,
        "settling_time_s": settling,
    }


def initial_tilt_response(
    plant: control.StateSpace,
    controller: control.StateSpace,
    theta0_rad: float = math.pi / 180,
    duration_s: float = 5.0,
    dt_s: float = 1e-3,
    progress: Callable[[float], None] | None = None,
) -> Response:
    """Release the closed loop from an initial tilt with the controller at rest (the paper's test).

    Parameters
    ----------
    plant : control.StateSpace
        SISO plant, input U [V], output theta [rad].
    controller : control.StateSpace
        Controller, inputs the measured signals (a single unnamed input is the tilt error
        e = w - theta [rad], see :func:`sbtwb_sim.analysis.closed_loop`), output U [V].
    theta0_rad : float
        Initial tilt [rad]; the paper uses pi/180 (1 degree).
    duration_s : float
        Length of the window [s].
    dt_s : float
        Sample step [s]; the solution is exact at the samples (matrix exponential).
    progress : callable, optional
        Called with the fraction done (0..1) about every 10 % of the samples, and with 1.0 at
        the end. Memory is about ``(n + 4) * 8`` bytes per sample for a closed loop of ``n``
        states; the caller bounds ``duration_s / dt_s``.

    Returns
    -------
    Response
        Samples and metrics (see the module docstring for the definitions).
    """
    for key, value in (("duration_s", duration_s), ("dt_s", dt_s)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise InputError("must be a positive finite number", key=key, value=value)
    if dt_s > duration_s:
        raise InputError("must not exceed duration_s", key="dt_s", value=dt_s)
    cl = closed_loop(plant, controller)
    steps = round(duration_s / dt_s)
    time = np.arange(steps + 1) * dt_s
    x = np.concatenate([initial_state(plant, float(theta0_rad)), np.zeros(controller.nstates)])
    A = np.asarray(cl.A, dtype=float)
    phi = scipy.linalg.expm(A * dt_s)
    states = np.empty((steps + 1, A.shape[0]))
    states[0] = x
    every = max(1, steps // 10) if progress is not None else steps + 1
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            x = phi @ x
            states[k + 1] = x
            if (k + 1) % every == 0 and k + 1 < steps:
                progress((k + 1) / steps)  # type: ignore[misc]
        outputs = states @ np.asarray(cl.C, dtype=float).T  # w = 0: no D term
    tilt = outputs[:, 0]
    voltage = outputs[:, 1]
    metrics = tilt_metrics(time, tilt, float(theta0_rad))
    if progress is not None:
        progress(1.0)
    finite_u = np.all(np.isfinite(voltage))
    return Response(
        time_s=time,
        tilt_rad=tilt,
        voltage_v=voltage,
        plant_states=states[:, : plant.nstates],
        theta0_rad=float(theta0_rad),
        peak_abs_voltage_v=float(np.max(np.abs(voltage))) if finite_u else math.inf,
        final_abs_tilt_rad=float(abs(tilt[-1])),
        final_voltage_v=float(voltage[-1]),
        **metrics,  # type: ignore[arg-type]
    )
