"""A scenario's ``[ride]`` table: how the steerable bicycle rides (``scenarios/README.md``).

Only the ``steer`` model kind reads it. Every default leaves the run as it was without the
table: the speed of ``wheels.forward_speed_m_s`` held, the steering servo straight ahead, the
lean reference 0, the servo as built.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..schema import Key, check_fields, err

__all__ = ["RIDE_KEYS", "STEERING_MODES", "RideSettings"]

STEERING_MODES = ("hold", "lean", "handover")
"""``hold``: the servo holds the turn's steady steer angle, the flywheel balances; ``lean``:
steer into the fall (the flywheel's command is not applied); ``handover``: the flywheel below
the handover speed, steering into the fall at and above it."""

_F = "float"
RIDE_KEYS: tuple[Key, ...] = (
    Key("speed_change_s", "optional_float", 0.0, 3600.0),
    Key("final_speed_m_s", _F, -20.0, 20.0),
    Key("speed_ramp_s", _F, 0.0, 3600.0),
    Key("turn_radius_m", "optional_float", -1000.0, 1000.0),
    Key("steer_deg", "optional_float", -60.0, 60.0, lo_open=True, hi_open=True),
    Key("turn_start_s", _F, 0.0, 3600.0),
    Key("turn_ramp_s", _F, 0.0, 3600.0),
    Key("lean_trim_rad_per_rad_s", _F, -1.0, 1.0),
    Key("steering", "choice", choices=STEERING_MODES),
    Key("steer_frequency_hz", _F, 0.0, 100.0, lo_open=True),
    Key("steer_damping", _F, 0.0, 10.0, lo_open=True),
    Key("steer_min_speed_m_s", _F, 0.0, 20.0, lo_open=True),
    Key("steer_limit_deg", _F, 0.0, 60.0, lo_open=True, hi_open=True),
    Key("handover_speed_m_s", _F, 0.0, 20.0, lo_open=True),
    Key("servo_kp_n_m_rad", "optional_float", 0.0, 1.0e4, lo_open=True),
    Key("servo_kv_n_m_s_rad", "optional_float", 0.0, 1.0e3),
    Key("servo_torque_limit_n_m", "optional_float", 0.0, 1.0e3, lo_open=True),
)
"""The keys of ``[ride]`` and their ranges (``scenarios/README.md`` documents the same)."""


@dataclass(frozen=True)
class RideSettings:
    """How the steerable bicycle rides.

    Attributes
    ----------
    speed_change_s : float or None
        When the rear drive's target starts moving from ``wheels.forward_speed_m_s`` to
        ``final_speed_m_s`` [s]; None: the start speed is held.
    final_speed_m_s : float
        The target after the change [m/s] (0: stop).
    speed_ramp_s : float
        The change's duration, linear in time [s] (0: a step).
    turn_radius_m : float or None
        The turn's radius [m], > 0 to the left (+y, lean theta > 0), < 0 to the right; None or 0:
        straight. It sets the lean reference atan(v^2 / (g R)) (v the drive's target speed) and,
        unless ``steer_deg`` is given, the steer angle of the turn's kinematics
        (:func:`~sbtwb_sim.riding.steering.steer_for_turn`).
    steer_deg : float or None
        The steer angle the turn holds [deg] (> 0: left), instead of the one from the radius.
    turn_start_s, turn_ramp_s : float
        When the turn begins [s] and how long the steer angle and lean reference take to reach
        the turn's, linear in time [s].
    lean_trim_rad_per_rad_s : float
        The balance-point trim [rad per rad/s]: the lean reference moves by this gain times the
        flywheel's speed, so that the flywheel settles at a constant speed where the
        reference is the bicycle's own equilibrium lean of the turn (which the wheels'
        gyroscopic moments and the tyres' crowns move off atan(v^2 / (g R))); 0: no trim.
    steering : {"hold", "lean", "handover"}
        The steering law (:data:`STEERING_MODES`).
    steer_frequency_hz, steer_damping : float
        The lean dynamics the steer-into-the-fall law places (natural frequency [Hz] and damping
        ratio of the point-mass bicycle, :class:`~sbtwb_sim.riding.steering.RideLaw`). 1.5 Hz and
        0.7: assumption, a lean loop well inside the steering servo's bandwidth.
    steer_min_speed_m_s : float
        The speed below which the law's gains stop growing as 1 / v^2 [m/s].
    steer_limit_deg : float
        The largest steer angle the laws command [deg].
    handover_speed_m_s : float
        The handover speed [m/s] (measured forward speed): the flywheel alone below, the
        steering alone at and above. 2.5 m/s: between the speed above which the steering alone
        balances the paper's bicycle and the flywheel's 15 V limit (docs/riding.md).
    servo_kp_n_m_rad, servo_kv_n_m_s_rad, servo_torque_limit_n_m : float or None
        The steering servo's stiffness [N m/rad], damping [N m s/rad] and torque limit [N m];
        None: as built (:class:`~sbtwb_sim.physics.steer_flywheel.SteerGeometry`).
    """

    speed_change_s: float | None = None
    final_speed_m_s: float = 0.0
    speed_ramp_s: float = 1.0
    turn_radius_m: float | None = None
    steer_deg: float | None = None
    turn_start_s: float = 0.0
    turn_ramp_s: float = 0.0
    lean_trim_rad_per_rad_s: float = 0.0
    steering: str = "hold"
    steer_frequency_hz: float = 1.5
    steer_damping: float = 0.7
    steer_min_speed_m_s: float = 1.0
    steer_limit_deg: float = 30.0
    handover_speed_m_s: float = 2.5
    servo_kp_n_m_rad: float | None = None
    servo_kv_n_m_s_rad: float | None = None
    servo_torque_limit_n_m: float | None = None

    def __post_init__(self) -> None:
        check_fields(self, RIDE_KEYS, "ride")
        if self.steer_deg is not None and self.turn_radius_m:
            raise err(
                None,
                "ride.steer_deg",
                self.steer_deg,
                "give turn_radius_m or steer_deg, not both",
            )

    @property
    def active(self) -> bool:
        """Whether the loop has anything to do each sample (not the defaults)."""
        return self != RideSettings()

    @property
    def turning(self) -> bool:
        """A turn is asked for (a radius or a steer angle)."""
        return bool(self.turn_radius_m) or self.steer_deg is not None
