"""The motor drive: the voltage a driver can apply, from its supply and its current limit.

MuJoCo's ``dcmotor`` without inductance takes the voltage U and gives the current
``i = (U - e_b) / R`` with the back-EMF ``e_b = a K phi_dot`` (K = sqrt(Km Ke), the one constant
MuJoCo uses for torque and back-EMF; a the gear ratio; phi_dot the flywheel's speed relative to
the frame). The driver applies at most ``+-supply_v``; with a current limit I_max it also keeps
``|i| <= I_max``, i.e. ``U`` in ``[e_b - R I_max, e_b + R I_max]``. When the two do not meet
(``|e_b| > supply_v + R I_max``: the flywheel spins faster than the supply can hold) the supply
bound nearest the window is applied and the current exceeds the limit.

:class:`Drive` is one driver; :class:`DriveBank` the drivers of a batch, whose bounds are one
array operation per loop sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..plant import BikeParameters, bike_or_default

__all__ = ["Drive", "DriveBank", "motor_constant", "voltage_bounds"]


def motor_constant(params: BikeParameters | None = None) -> float:
    """The dcmotor's effective constant K = sqrt(Km Ke) [N m/A = V s/rad], as MuJoCo uses it.

    MuJoCo's dcmotor uses one constant for torque (K i) and back-EMF (K omega); with Km = Ke (Table
    I) it is both of them. ``params`` defaults to Table I.
    """
    p = bike_or_default(params)
    return math.sqrt(p.Km * p.Ke)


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


@dataclass(frozen=True)
class Drive:
    """One motor driver and the motor it drives.

    Attributes
    ----------
    supply_v : float or None
        The supply [V]; None is unlimited.
    current_limit_a : float or None
        The driver's current limit I_max [A]; None is none.
    motor_constant : float
        K = sqrt(Km Ke) [V s/rad = N m/A].
    resistance_ohm : float
        The winding resistance R [ohm].
    gear_ratio : float
        a, motor speed over flywheel speed [-].
    """

    supply_v: float | None
    current_limit_a: float | None
    motor_constant: float
    resistance_ohm: float
    gear_ratio: float = 1.0

    @classmethod
    def of(
        cls, params: BikeParameters, supply_v: float | None, current_limit_a: float | None
    ) -> Drive:
        """The drive of a bicycle's motor on a supply [V] with a driver's current limit [A]."""
        return cls(supply_v, current_limit_a, motor_constant(params), params.R, params.a)

    @property
    def back_emf_constant(self) -> float:
        """``a K`` [V s/rad]: the back-EMF per rad/s of the flywheel."""
        return self.gear_ratio * self.motor_constant

    @property
    def supply_limit_v(self) -> float:
        """The supply's bound [V] (inf when unlimited)."""
        return math.inf if self.supply_v is None else float(self.supply_v)

    @property
    def current_window_v(self) -> float:
        """Half the width of the current limit's voltage window, ``R I_max`` [V] (inf: none)."""
        limit = self.current_limit_a
        return self.resistance_ohm * limit if limit else math.inf

    @property
    def speed_limit_rad_s(self) -> float:
        """The flywheel speed whose back-EMF spends the whole supply, ``supply_v / (a K)``
        [rad/s] (inf when unlimited)."""
        if self.supply_v is None:
            return math.inf
        return float(self.supply_v) / self.back_emf_constant

    def bounds(self, wheel_speed_rad_s: float) -> tuple[float, float]:
        """The voltage this driver can apply at a flywheel speed [V]: :func:`voltage_bounds`."""
        back_emf = self.back_emf_constant * wheel_speed_rad_s
        return voltage_bounds(self.supply_v, self.current_limit_a, back_emf, self.resistance_ohm)

    def current_a(self, voltage_v: np.ndarray, wheel_speed_rad_s: np.ndarray) -> np.ndarray:
        """The motor current ``(U - a K phi_dot) / R`` [A] of held voltages and speeds."""
        return (voltage_v - self.back_emf_constant * wheel_speed_rad_s) / self.resistance_ohm

    def energy_j(
        self, voltage_v: np.ndarray, wheel_speed_rad_s: np.ndarray, period_s: float
    ) -> float:
        """The energy drawn from the supply over held voltages [J].

        ``sum_k U_k (U_k - a K (phi_dot_k + phi_dot_{k+1}) / 2) / R T``: the current
        trapezoidal over each held period of ``period_s`` [s]; the last sample holds nothing.
        """
        if voltage_v.size <= 1:
            return 0.0
        m = voltage_v.size - 1
        held, speed = voltage_v[:m], wheel_speed_rad_s
        mean_speed = 0.5 * (speed[:m] + speed[1 : m + 1])
        drawn = held * (held - self.back_emf_constant * mean_speed) / self.resistance_ohm
        return float(np.sum(drawn) * period_s)


class DriveBank:
    """The drivers of a batch, their bounds one array operation per loop sample.

    Parameters
    ----------
    drives : sequence of Drive
        One per bicycle.
    """

    def __init__(self, drives: Sequence[Drive]) -> None:
        self.drives = list(drives)
        self.supply_v = np.array([d.supply_limit_v for d in self.drives])
        self.back_emf_constant = np.array([d.back_emf_constant for d in self.drives])
        self.current_window_v = np.array([d.current_window_v for d in self.drives])
        self.current_limited = bool(any(d.current_limit_a is not None for d in self.drives))

    def supply_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The supplies' bounds ``(lo, hi)`` [V], the bounds of every sample without a current
        limit."""
        return -self.supply_v, self.supply_v.copy()

    def bounds(self, wheel_speed_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every driver's ``(lo, hi)`` [V] at these flywheel speeds (:func:`voltage_bounds`)."""
        vmax, width = self.supply_v, self.current_window_v
        back_emf = self.back_emf_constant * wheel_speed_rad_s
        lo = np.maximum(-vmax, back_emf - width)
        hi = np.minimum(vmax, back_emf + width)
        empty = lo > hi
        if empty.any():
            edge = np.where(back_emf > 0, vmax, -vmax)
            lo = np.where(empty, edge, lo)
            hi = np.where(empty, edge, hi)
        return lo, hi
