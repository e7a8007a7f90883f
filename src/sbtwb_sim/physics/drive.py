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

Options of the drive (all off by default, ``docs/loop.md``):

- a **battery** (:class:`~sbtwb_sim.settings.BatteryConfig`) instead of the ideal supply: the
  bounds of sample k are the terminal voltages at full duty, where battery and winding are in
  series (``i = (V_t - e_b) / R``, ``V_t = E - R_b i``): ``(E R + R_b e_b) / (R + R_b)`` and
  ``-(E R - R_b e_b) / (R + R_b)`` for the open-circuit voltage E at the present state of
  charge; each period's charge ``i_b T`` lowers the state of charge, the battery current
  ``i_b = P / V_t`` of the motor's power ``P = U i`` through an ideal H-bridge (``V_t`` the
  upper root of ``V_t^2 - E V_t + R_b P = 0`` below full duty);
- a **supply cap** per sample (a fault's sag): the supply is at most the cap;
- a **dead band** d: the driver gives ``0`` for ``|U| <= d`` and ``U - d sign(U)`` beyond;
- a **PWM** of b bits: the voltage is rounded to a multiple of ``V_s / 2**b`` of the present
  supply V_s (after the bounds, so it can leave the current window by half a step).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..plant import BikeParameters, bike_or_default
from ..settings import BatteryConfig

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
    battery : BatteryConfig or None
        The battery that is the supply (None: the ideal ``supply_v``).
    dead_band_v : float
        The driver's dead band [V] (0: none).
    pwm_bits : int
        The PWM's resolution [bits] (0: continuous).
    """

    supply_v: float | None
    current_limit_a: float | None
    motor_constant: float
    resistance_ohm: float
    gear_ratio: float = 1.0
    battery: BatteryConfig | None = None
    dead_band_v: float = 0.0
    pwm_bits: int = 0

    @classmethod
    def of(
        cls,
        params: BikeParameters,
        supply_v: float | None,
        current_limit_a: float | None,
        *,
        battery: BatteryConfig | None = None,
        dead_band_v: float = 0.0,
        pwm_bits: int = 0,
    ) -> Drive:
        """The drive of a bicycle's motor on a supply [V] with a driver's current limit [A]
        (and the options of the module docstring)."""
        return cls(
            supply_v,
            current_limit_a,
            motor_constant(params),
            params.R,
            params.a,
            battery,
            dead_band_v,
            pwm_bits,
        )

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
        self.resistance_ohm = np.array([d.resistance_ohm for d in self.drives])
        self.dead_band_v = np.array([d.dead_band_v for d in self.drives])
        self.pwm_steps = np.array([2.0**d.pwm_bits if d.pwm_bits else 0.0 for d in self.drives])
        self.shaped = bool(self.dead_band_v.any() or self.pwm_steps.any())
        self._batteries = [d.battery for d in self.drives]
        self.battery_rows = np.array([b is not None for b in self._batteries])
        self.soc = np.array([b.soc if b is not None else 1.0 for b in self._batteries])
        self._full = (-self.supply_v, self.supply_v.copy())
        self.supply_now = self.supply_v.copy()
        self.any_battery = bool(self.battery_rows.any())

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

    def bounds_at(
        self, wheel_speed_rad_s: np.ndarray, cap_v: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Every driver's ``(lo, hi)`` [V] of this sample: the batteries' full-duty terminal
        voltages, the supply caps ``cap_v`` [V] (None: none) and the current windows; sets
        :attr:`supply_now` (the largest magnitude the supply gives)."""
        back_emf = self.back_emf_constant * wheel_speed_rad_s
        hi_s = self.supply_v.copy()
        lo_s = -hi_s
        if self.any_battery:
            for i in np.flatnonzero(self.battery_rows):
                lo_s[i], hi_s[i] = self._full_duty_v(i, float(back_emf[i]))
        if cap_v is not None:
            np.minimum(hi_s, cap_v, out=hi_s)
            np.maximum(lo_s, -cap_v, out=lo_s)
        self.supply_now = np.maximum(hi_s, -lo_s)
        self._full = (lo_s, hi_s)
        if not self.current_limited:
            return lo_s, hi_s
        width = self.current_window_v
        lo = np.maximum(lo_s, back_emf - width)
        hi = np.minimum(hi_s, back_emf + width)
        empty = lo > hi
        if empty.any():
            edge = np.where(back_emf > 0, hi_s, lo_s)
            lo = np.where(empty, edge, lo)
            hi = np.where(empty, edge, hi)
        return lo, hi

    def _full_duty_v(self, i: int, back_emf_v: float) -> tuple[float, float]:
        """Battery i's terminal voltage at full duty either way [V]: ``(lo, hi)``.

        At full duty the battery and the winding are in series: ``i = (V_t - e_b) / R`` with
        ``V_t = E - R_b i`` gives ``V_t = (E R + R_b e_b) / (R + R_b)``, and the reverse
        ``-(E R - R_b e_b) / (R + R_b)`` (E the open-circuit voltage at the present charge).
        """
        battery = self._batteries[i]
        assert battery is not None
        emf = battery.open_circuit_v(float(self.soc[i]))
        r_b, r = battery.internal_resistance_ohm, float(self.resistance_ohm[i])
        if r_b == 0.0:
            return -emf, emf
        return -(emf * r - r_b * back_emf_v) / (r + r_b), (emf * r + r_b * back_emf_v) / (r + r_b)

    def shape(self, voltage_v: np.ndarray) -> np.ndarray:
        """The voltage the driver makes of ``voltage_v`` [V]: dead band, then PWM steps of the
        present supply (module docstring)."""
        out = voltage_v
        if self.dead_band_v.any():
            d = self.dead_band_v
            out = np.where(np.abs(out) <= d, 0.0, out - d * np.sign(out))
        if self.pwm_steps.any():
            step = np.where(self.pwm_steps > 0, self.supply_now / np.maximum(self.pwm_steps, 1), 0)
            quantised = np.rint(out / np.where(step > 0, step, 1.0)) * step
            out = np.where(step > 0, np.clip(quantised, -self.supply_now, self.supply_now), out)
        return out

    def draw(self, voltage_v: np.ndarray, wheel_speed_rad_s: np.ndarray, period_s: float) -> None:
        """Account the period's charge on the batteries: ``i_b T`` with the battery current
        ``i_b = P / V_t`` of the motor's power ``P = U i`` [W] at the start of the period (held
        voltages ``voltage_v`` [V], flywheel speeds [rad/s]); ``V_t`` is ``|U|`` at full duty,
        else the upper root of ``V_t^2 - E V_t + R_b P = 0``."""
        if not self.any_battery:
            return
        current = (voltage_v - self.back_emf_constant * wheel_speed_rad_s) / self.resistance_ohm
        power = voltage_v * current
        for i in np.flatnonzero(self.battery_rows):
            battery = self._batteries[i]
            assert battery is not None
            emf = battery.open_circuit_v(float(self.soc[i]))
            u, p = abs(float(voltage_v[i])), float(power[i])
            disc = emf * emf - 4.0 * battery.internal_resistance_ohm * p
            full = voltage_v[i] >= self._full[1][i] or voltage_v[i] <= self._full[0][i]
            v_t = 0.5 * (emf + math.sqrt(disc)) if disc >= 0.0 and not full else u
            v_t = max(v_t, u, 1e-12)
            drawn = p / v_t * period_s
            self.soc[i] = min(1.0, max(0.0, self.soc[i] - drawn / (3600.0 * battery.capacity_ah)))
