"""The turn's kinematics and the steering laws of a ride, one sample at a time.

Turn kinematics (small slip, the bicycle's kinematic steering): a steer angle delta about an
axis tilted ``lam`` from the vertical turns the front wheel's ground track by delta_f with
``tan(delta_f) = tan(delta) cos(lam)`` (upright), and a wheelbase ``w`` then rolls on a circle of
radius ``R = w / tan(delta_f)`` (Meijaard et al. 2007, section 6: the kinematic steer-to-yaw
relation of the Whipple model at zero lean). The steady lean of a turn balances gravity against
the centripetal acceleration: ``tan(theta) = v^2 / (g R)`` (a point mass on a massless wheel).

The steer-into-the-fall law is the point-mass bicycle of Astrom, Klein and Lennartsson,
"Bicycle dynamics and control", IEEE Control Systems Magazine 25(4), 2005, eq. (5) without its
steer-rate term: ``h theta'' = g theta - (v^2 cos(lam) / w) delta`` (h the height of the centre of
mass). With ``delta = k_theta (theta - theta_ref) + k_rate theta'`` its lean has the natural
frequency ``omega`` and damping ratio ``zeta`` when

    k_theta = w (g + h omega^2) / (v^2 cos(lam)),   k_rate = 2 zeta omega h w / (v^2 cos(lam)),

the speed in these gains held at ``steer_min_speed_m_s`` or above. Sign: theta > 0 leans to +y
(left), delta > 0 steers left; steering towards the lean brings the wheels back under the mass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .settings import RideSettings

__all__ = ["RideLaw", "lean_for_turn", "steer_for_turn"]


def steer_for_turn(radius_m: float, wheelbase_m: float, axis_tilt_rad: float) -> float:
    """The steady steer angle [rad] of a turn of radius ``radius_m`` [m] (> 0 left), from
    ``tan(delta) cos(lam) = w / R``; 0 for a radius of 0 (straight)."""
    if radius_m == 0.0:
        return 0.0
    return math.atan(wheelbase_m / (radius_m * math.cos(axis_tilt_rad)))


def radius_for_steer(steer_rad: float, wheelbase_m: float, axis_tilt_rad: float) -> float:
    """The radius [m] the steer angle ``steer_rad`` [rad] rolls on (inf when straight)."""
    turn = math.tan(steer_rad) * math.cos(axis_tilt_rad)
    return wheelbase_m / turn if turn != 0.0 else math.inf


def lean_for_turn(speed_m_s: float | np.ndarray, radius_m: float, g: float) -> np.ndarray:
    """The steady lean [rad] of a turn, ``atan(v^2 / (g R))`` (> 0 for a left turn)."""
    v = np.asarray(speed_m_s, dtype=float)
    if radius_m == 0.0 or math.isinf(radius_m):
        return np.zeros_like(v)
    return np.arctan(v * v / (g * radius_m))


def _durations(rides: Sequence[RideSettings], what: str) -> np.ndarray:
    """The speed change's or the turn's ramp durations [s]."""
    return np.array([getattr(r, f"{what}_ramp_s") for r in rides], dtype=float)


def _ramp(t: float, start: np.ndarray, duration: np.ndarray) -> np.ndarray:
    """0 before ``start`` [s], then linear to 1 over ``duration`` [s] (0: a step)."""
    ramping = duration > 0.0
    part = np.where(ramping, (t - start) / np.where(ramping, duration, 1.0), 1.0)
    return np.where(t >= start, np.minimum(part, 1.0), 0.0)


class RideLaw:
    """The ride of N bicycles: drive target, steer command, lean reference and the flywheel's
    share, per sample (module docstring).

    Parameters
    ----------
    rides : sequence of RideSettings
        One per bicycle.
    start_speeds_m_s : sequence of float
        Each one's ``wheels.forward_speed_m_s`` [m/s].
    wheelbases_m, com_heights_m : sequence of float
        Wheelbase [m] and height of the centre of mass of the whole bicycle [m].
    axis_tilt_rad, g : float
        The steering axis tilt [rad] and gravity [m/s^2].
    """

    def __init__(
        self,
        rides: Sequence[RideSettings],
        start_speeds_m_s: Sequence[float],
        wheelbases_m: Sequence[float],
        com_heights_m: Sequence[float],
        axis_tilt_rad: float,
        g: float,
    ) -> None:
        self.rides, self.g, self.cos_lam = list(rides), g, math.cos(axis_tilt_rad)
        self.v0 = np.asarray(start_speeds_m_s, dtype=float)
        self.w, self.h = np.asarray(wheelbases_m, float), np.asarray(com_heights_m, float)
        steers, radii = [], []
        for r, w in zip(self.rides, self.w, strict=True):
            if r.steer_deg is not None:
                delta = math.radians(r.steer_deg)
                radius = radius_for_steer(delta, float(w), axis_tilt_rad)
            else:
                radius = r.turn_radius_m or 0.0
                delta = steer_for_turn(radius, float(w), axis_tilt_rad)
            steers.append(delta)
            radii.append(radius)
        self.turn_steer, self.radius = np.array(steers), np.array(radii)
        self.mode = np.array([r.steering for r in self.rides])
        self.limit = np.radians([r.steer_limit_deg for r in self.rides])
        self.v_min = np.array([r.steer_min_speed_m_s for r in self.rides])
        omega = 2 * math.pi * np.array([r.steer_frequency_hz for r in self.rides])
        zeta = np.array([r.steer_damping for r in self.rides])
        self._k_theta = self.w * (g + self.h * omega**2) / self.cos_lam  # times 1 / v^2
        self._k_rate = 2 * zeta * omega * self.h * self.w / self.cos_lam
        self.trim = np.array([r.lean_trim_rad_per_rad_s for r in self.rides])
        self.handover = np.array([r.handover_speed_m_s for r in self.rides])
        changes = [math.inf if r.speed_change_s is None else r.speed_change_s for r in self.rides]
        self._change_at, self._change_for = np.array(changes), _durations(self.rides, "speed")
        self._v_final = np.array([r.final_speed_m_s for r in self.rides])
        self._turn_at = np.array([r.turn_start_s for r in self.rides])
        self._turn_for = _durations(self.rides, "turn")

    def speed(self, t: float) -> np.ndarray:
        """The rear drive's target speed [m/s] at time t [s]."""
        share = _ramp(t, self._change_at, self._change_for)
        return np.where(share > 0.0, self.v0 + share * (self._v_final - self.v0), self.v0)

    def turn_share(self, t: float) -> np.ndarray:
        """How far into the turn, 0 to 1, at time t [s]."""
        return _ramp(t, self._turn_at, self._turn_for)

    def lean_reference(
        self, t: float, speed_m_s: np.ndarray, wheel_speed_rad_s: np.ndarray
    ) -> np.ndarray:
        """The lean the turn needs [rad] at time t [s], at the target speeds [m/s], trimmed by
        the flywheel's speed [rad/s] (``lean_trim_rad_per_rad_s``)."""
        turning = self.radius != 0.0
        scale = np.divide(1.0, self.g * self.radius, out=np.zeros(self.radius.size), where=turning)
        lean = np.arctan(speed_m_s**2 * scale)
        return self.turn_share(t) * lean + self.trim * wheel_speed_rad_s

    def steering_share(self, speed_m_s: np.ndarray) -> np.ndarray:
        """Whether the steering law acts, 0 or 1 (``hold``: 0, ``lean``: 1, ``handover``: 1 at
        and above the handover speed), at the measured forward speeds [m/s]."""
        above = np.abs(speed_m_s) >= self.handover
        return np.where(self.mode == "lean", 1.0, np.where(self.mode == "handover", above, 0.0))

    def flywheel_share(self, speed_m_s: np.ndarray) -> np.ndarray:
        """Whether the flywheel controller's voltage is applied, 0 or 1: where the steering
        law does not act.

        A switch, not a blend: the paper's flywheel controllers are designed for the unstable
        bicycle, and with the steering also acting (a stabilised plant) they oscillate and
        lose it (docs/riding.md)."""
        return 1.0 - self.steering_share(speed_m_s)

    def steer(
        self,
        t: float,
        lean_error: np.ndarray,
        lean_rate: np.ndarray,
        speed_m_s: np.ndarray,
        share: np.ndarray,
    ) -> np.ndarray:
        """The steer command [rad]: the turn's steer angle plus ``share`` times the
        steer-into-the-fall law on ``lean_error`` = theta - theta_ref [rad] and the lean rate
        [rad/s] at the measured speeds [m/s] (riding forward), within the steer limit."""
        v = np.maximum(np.abs(speed_m_s), self.v_min)
        inv = 1.0 / (v * v)
        feedback = self._k_theta * inv * lean_error + self._k_rate * inv * lean_rate
        command = self.turn_share(t) * self.turn_steer + share * feedback
        return np.clip(command, -self.limit, self.limit)
