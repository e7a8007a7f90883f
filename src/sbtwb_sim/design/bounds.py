"""Physical bounds on the largest tilt any controller can bring back, from Table I's physics.

Three bounds, each for a start from rest (theta0, theta_dot = phi_dot = 0):

``static_bound_deg``
    The motor's stall torque ``tau_stall = a Km U_max / R`` (at phi_dot = 0) must exceed the
    gravity moment: ``theta0 < asin(tau_stall / (B_ g))`` with ``B_ = m1 h1 + m2 h2`` (5.976 deg
    for Table I at 15 V). It ignores the back-EMF, so every real bound is below it.
``linear_capture_bound_deg``
    The linear model of eq. (5) has one unstable mode, eigenvalue ``lambda > 0``. With ``w`` its
    left eigenvector (``w^T A = lambda w^T``) the mode coordinate ``z = w^T x`` obeys
    ``z' = lambda z + (w^T B) U`` whatever the other modes do. Starting from rest,
    ``z0 = w_theta theta0``; ``|U| <= U_max`` can make ``z`` decrease only while
    ``lambda |z| < |w^T B| U_max``, so a start is recoverable only if
    ``|theta0| < |w^T B| U_max / (lambda |w_theta|)`` (5.785 deg for Table I at 15 V). This is the
    exact recoverable set of the saturated linear plant along the theta axis; the nonlinear
    plant (sin theta) allows slightly more (5.795 deg with the full voltage held, an independent
    ODE solve in the tests).
``current_limit_bound_deg``
    With the driver limiting the current to ``I_max``, the torque is at most ``a Km I_max``:
    ``theta0 < asin(a Km I_max / (B_ g))`` (2.124 deg at 20 A). The back-EMF can only lower it.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from ..errors import InputError
from ..plant import BikeParameters, bike_or_default, plant_matrices
from ..settings import SUPPLY_V

__all__ = [
    "current_limit_bound_deg",
    "linear_capture_bound_deg",
    "static_bound_deg",
    "unstable_mode",
]


def _positive(value: float, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise InputError("must be a positive number", key=key, value=value)
    if not math.isfinite(value):
        raise InputError("must be finite", key=key, value=value)
    return float(value)


def _asin_deg(ratio: float) -> float:
    """``asin(ratio)`` in degrees; 90 deg when the ratio reaches 1 (every tilt recoverable)."""
    return 90.0 if ratio >= 1.0 else math.degrees(math.asin(ratio))


def static_bound_deg(params: BikeParameters | None = None, supply_v: float = SUPPLY_V) -> float:
    """``asin(tau_stall / (B_ g))`` [deg], ``tau_stall = a Km U_max / R`` (module docstring)."""
    p = bike_or_default(params)
    u = _positive(supply_v, "supply_v")
    return _asin_deg(p.a * p.Km * u / p.R / (p.gravity_moment * p.g))


def current_limit_bound_deg(params: BikeParameters | None = None, current_a: float = 20.0) -> float:
    """``asin(a Km I_max / (B_ g))`` [deg]: the torque bound of a current-limited driver."""
    p = bike_or_default(params)
    i = _positive(current_a, "current_limit_a")
    return _asin_deg(p.a * p.Km * i / (p.gravity_moment * p.g))


def unstable_mode(params: BikeParameters | None = None) -> tuple[float, np.ndarray]:
    """The unstable eigenvalue of eq. (5) and its left eigenvector, scaled to ``w_theta = 1``.

    Returns
    -------
    lam : float
        The unstable eigenvalue [1/s].
    w : ndarray, shape (3,)
        Left eigenvector over ``[theta, theta_dot, phi_dot]``: ``w @ A = lam w``, ``w[0] = 1``.
    """
    A, _, _, _ = plant_matrices(bike_or_default(params))
    values, left = scipy.linalg.eig(A, left=True, right=False)
    i = int(np.argmax(values.real))
    lam = float(values[i].real)
    w = np.real(left[:, i])
    return lam, w / w[0]


def linear_capture_bound_deg(
    params: BikeParameters | None = None, supply_v: float = SUPPLY_V
) -> float:
    """``|w^T B| U_max / (lambda |w_theta|)`` [deg]: the largest start from rest any bounded input
    returns upright on the linear plant (module docstring)."""
    p = bike_or_default(params)
    u = _positive(supply_v, "supply_v")
    _, B, _, _ = plant_matrices(p)
    lam, w = unstable_mode(p)
    return math.degrees(abs(float(w @ B[:, 0])) * u / lam)
