"""What one simulated run produces: time series, body poses, events and summary figures.

Every array has one row per controller sample (``time_s``), from t = 0 to the end of the run (or
the fall). The simulation fills it; the CLI tables, the JSON output and the Rerun recordings
read it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["OUTCOMES", "Event", "RunResult"]

Outcome = Literal["balanced", "drifting", "upright", "fell", "diverged"]
OUTCOMES: tuple[str, ...] = ("balanced", "drifting", "upright", "fell", "diverged")


@dataclass(frozen=True)
class Event:
    """Something that happened at one instant of a run.

    Attributes
    ----------
    time_s : float
        Simulated time [s].
    kind : str
        ``"push"``, ``"wind_on"``, ``"wind_off"``, ``"load_on"``, ``"load_off"``, ``"fell"``,
        ``"diverged"``, ``"settled"``, ``"drifting"``, ``"outcome"``.
    message : str
        A sentence for a log.
    data : dict
        Numbers behind it (force, mass, ...), SI units.
    """

    time_s: float
    kind: str
    message: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunResult:
    """One controller in one scenario.

    Attributes
    ----------
    controller : str
        The controller's name.
    outcome : {"balanced", "drifting", "upright", "fell", "diverged"}
        See ``scenarios/README.md`` and :mod:`sbtwb_sim.task.outcome`.
    time_s : ndarray, shape (N,)
        Sample times [s].
    tilt_rad, tilt_rate_rad_s : ndarray, shape (N,)
        True tilt theta [rad] and its rate [rad/s] (MuJoCo's ``tilt`` joint).
    tilt_measured_rad : ndarray, shape (N,)
        The tilt the controller saw [rad] (equal to ``tilt_rad`` with the ideal sensor).
    wheel_speed_rad_s : ndarray, shape (N,)
        Flywheel speed relative to the frame, phi_dot [rad/s].
    wheel_speed_measured_rad_s : ndarray, shape (N,)
        The encoder's speed estimate [rad/s] (equal to the true one with the ideal sensor).
    voltage_cmd_v, voltage_applied_v : ndarray, shape (N,)
        Controller output and the voltage after the delay, the supply limit and the driver's
        current limit [V].
    current_a : ndarray, shape (N,)
        Motor current [A].
    disturbance_force_n : ndarray, shape (N,)
        Lateral disturbance force on the frame [N], positive towards +theta (push and wind).
    disturbance_torque_nm : ndarray, shape (N,)
        Its moment about the contact line plus the payload's static lean torque [N m].
    body_names : list of str
        MuJoCo bodies whose poses are stored (world body excluded).
    body_pos_m : ndarray, shape (N, len(body_names), 3)
        World positions of those bodies [m].
    body_quat_wxyz : ndarray, shape (N, len(body_names), 4)
        World orientations, unit quaternions (w, x, y, z).
    events : list of Event
        Pushes, wind, load changes, the fall, the outcome.
    fall_time_s : float or None
        When |theta| passed the fall limit [s].
    settling_time_s : float or None
        How long after the last disturbance (the start of the last push, wind start or stop,
        payload on or off; t = 0 without one) theta entered ``settle_band_deg`` for good, if it
        then stayed there for at least ``settle_hold_s`` (the one settling criterion,
        :mod:`sbtwb_sim.task.outcome`; 0 when the last disturbance left theta in the band) [s];
        None if it did not settle. The ``settled`` event is at the absolute time.
    max_abs_tilt_deg, max_abs_voltage_v, saturated_fraction, final_wheel_speed_rad_s, energy_j
        Summary figures: degrees, volts, share of samples whose held command the supply or the
        current limit changed, rad/s, and the net energy drawn from the supply, the integral of
        U i dt [J].
    physics_steps : int
        MuJoCo steps taken.
    wall_s : float
        Wall time of the simulation loop itself [s].
    seed : int
        The seed used.
    controller_order : int
        States of the controller.
    interrupted : bool
        The run was cut short by the user (Ctrl-C): the arrays end at the interruption and
        ``outcome`` judges only what was simulated.
    wheel_speed_trend_rad_s2 : float or None
        Slope of phi_dot fitted over the last quarter of the run (the late half of the drift
        rule's window) [rad/s^2] (None when not fitted: the run did not settle).
    wheel_angle_rad : ndarray, shape (N,) or None
        The flywheel's angle relative to the frame, phi [rad] (for the run's log); None when
        not recorded.
    drift_time_to_limit_s : float or None
        When that trend reaches the back-EMF limit, from the end of the run [s]; None when the
        acceleration does not persist or does not move the speed towards the limit
        (:func:`sbtwb_sim.task.outcome.drift`).
    steer_rad, lean_ref_rad : ndarray, shape (N,), or None
        On a ride of the steer kind (a scenario's ``[ride]``): the steer angle [rad] (> 0 left)
        and the lean reference theta_ref [rad] the controller held (the run is judged on
        theta - theta_ref); None otherwise.
    """

    controller: str
    outcome: Outcome
    time_s: np.ndarray
    tilt_rad: np.ndarray
    tilt_rate_rad_s: np.ndarray
    tilt_measured_rad: np.ndarray
    wheel_speed_rad_s: np.ndarray
    wheel_speed_measured_rad_s: np.ndarray
    voltage_cmd_v: np.ndarray
    voltage_applied_v: np.ndarray
    current_a: np.ndarray
    disturbance_force_n: np.ndarray
    disturbance_torque_nm: np.ndarray
    body_names: list[str]
    body_pos_m: np.ndarray
    body_quat_wxyz: np.ndarray
    events: list[Event]
    fall_time_s: float | None
    settling_time_s: float | None
    max_abs_tilt_deg: float
    max_abs_voltage_v: float
    saturated_fraction: float
    final_wheel_speed_rad_s: float
    energy_j: float
    physics_steps: int
    wall_s: float
    seed: int
    controller_order: int
    interrupted: bool = False
    wheel_speed_trend_rad_s2: float | None = None
    drift_time_to_limit_s: float | None = None
    wheel_angle_rad: np.ndarray | None = None
    mean_power_w: float = 0.0
    peak_current_a: float = 0.0
    steer_rad: np.ndarray | None = None
    lean_ref_rad: np.ndarray | None = None

    def summary(self) -> dict[str, Any]:
        """The record of ``sbtwb run --json`` (keys fixed by the CLI's documented schema)."""
        return {
            "controller": self.controller,
            "outcome": self.outcome,
            "max_abs_tilt_deg": self.max_abs_tilt_deg,
            "settling_time_s": self.settling_time_s,
            "max_abs_voltage_v": self.max_abs_voltage_v,
            "saturated_fraction": self.saturated_fraction,
            "final_wheel_speed_rad_s": self.final_wheel_speed_rad_s,
            "energy_j": self.energy_j,
            "mean_power_w": self.mean_power_w,
            "peak_current_a": self.peak_current_a,
            "physics_steps": self.physics_steps,
            "wall_s": self.wall_s,
            "interrupted": self.interrupted,
        }
