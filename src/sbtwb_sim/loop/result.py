"""A run's :class:`~sbtwb_sim.task.result.RunResult`, from the loop's records and the verdict.

Derived records, computed after the loop from the recorded samples (they do not feed back): the
motor current ``i_k = (U_k - a K phi_dot_k) / R``, the energy drawn from the supply
(:meth:`~sbtwb_sim.physics.drive.Drive.energy_j`), the encoder's speed estimate over the whole
run with the IMU, the disturbance moment about the contact line (the schedule's plus the
payload's lean) and the body poses.

Summary figures: ``mean_power_w`` is ``energy_j`` over the run's time; ``peak_current_a`` the
largest |i| at a sample on either side of its switch (the current moves monotonically with the
speed inside a period, so its extremes are at the ends); ``max_abs_voltage_v`` is the largest
applied |U|; ``saturated_fraction`` the
share of samples whose held command the bounds changed; ``physics_steps`` the MuJoCo steps taken
for that bicycle while its run went on (none after its last sample).
"""

from __future__ import annotations

import numpy as np

from ..physics.drive import Drive
from ..sensors import encoder_counts, encoder_speed
from ..task.judge import Verdict, judge
from ..task.result import RunResult
from ..task.termination import RunEnd
from .plan import BikePlan

__all__ = ["run_result"]


def _measured_speed(
    bike: BikePlan, wheel_angle: np.ndarray, wheel_speed: np.ndarray, period: float
) -> np.ndarray:
    """The flywheel speed the sensor reported [rad/s]: the encoder's with the IMU."""
    if bike.imu:
        counts = encoder_counts(wheel_angle, bike.sensor.encoder_ppr)
        return encoder_speed(counts, bike.sensor.encoder_ppr, period)
    return wheel_speed.copy()


def _power(
    drive: Drive, applied: np.ndarray, speed: np.ndarray, period: float
) -> tuple[float, float, float]:
    """The run's energy [J], mean power [W] and peak current [A] (module docstring)."""
    energy = drive.energy_j(applied, speed, period)
    n = applied.size
    if n == 0:
        return energy, 0.0, 0.0
    start = drive.current_a(applied, speed)
    peak = float(np.max(np.abs(start)))
    if n > 1:
        before = drive.current_a(applied[:-1], speed[1:])
        peak = max(peak, float(np.max(np.abs(before))))
    return energy, (energy / ((n - 1) * period) if n > 1 else 0.0), peak


def _verdict(
    bike: BikePlan,
    end: RunEnd,
    t: np.ndarray,
    judged: np.ndarray,
    wheel_speed: np.ndarray,
    period: float,
    name: str,
    interrupted: bool,
) -> Verdict:
    """The judge's verdict on the tilt ``judged`` [rad] (theta, or theta - theta_ref on a ride)."""
    return judge(
        t,
        judged,
        wheel_speed,
        end,
        bike.rules,
        period_s=period,
        speed_limit_rad_s=bike.drive.speed_limit_rad_s,
        scheduled=bike.schedule.events + bike.faults.events,
        name=name,
        interrupted=interrupted,
    )


def run_result(
    bike: BikePlan,
    end: RunEnd,
    records: tuple[np.ndarray, ...],
    poses: tuple[list[str], np.ndarray, np.ndarray],
    *,
    name: str,
    order: int,
    period: float,
    substeps: int,
    wall: float,
    interrupted: bool,
    ride: tuple[np.ndarray, np.ndarray] | None = None,
) -> RunResult:
    """One bicycle's result from its first ``end.count`` samples.

    ``records`` are this bicycle's rows of :meth:`~sbtwb_sim.loop.records.Records.by_bicycle`;
    ``poses`` the batch's body names and poses with this bicycle's column
    (:meth:`~sbtwb_sim.loop.bicycles.Bicycles.poses`, shape (samples, bodies, 3 and 4));
    ``ride`` its steer angle and lean reference rows on a ride (the run is then judged on
    theta - theta_ref).
    """
    n = end.count
    t = np.arange(n) * period
    tilt, tilt_rate, wheel_angle, wheel_speed, cmd, meas, applied, saturated = (
        a[:n].copy() for a in records
    )
    drive, schedule = bike.drive, bike.schedule
    steer, lean_ref = (None, None) if ride is None else (r[:n].copy() for r in ride)
    judged = tilt if lean_ref is None else tilt - lean_ref
    verdict = _verdict(bike, end, t, judged, wheel_speed, period, name, interrupted)
    lean = schedule.moment[:n] + schedule.load_offset[:n] * bike.params.g
    body_names, body_pos, body_quat = poses
    energy, mean_power, peak_current = _power(drive, applied, wheel_speed, period)
    return RunResult(
        controller=name,
        outcome=verdict.outcome,  # type: ignore[arg-type]
        time_s=t,
        tilt_rad=tilt,
        tilt_rate_rad_s=tilt_rate,
        tilt_measured_rad=meas,
        wheel_speed_rad_s=wheel_speed,
        wheel_speed_measured_rad_s=_measured_speed(bike, wheel_angle, wheel_speed, period),
        voltage_cmd_v=cmd,
        voltage_applied_v=applied,
        current_a=drive.current_a(applied, wheel_speed),
        disturbance_force_n=schedule.force[:n].copy(),
        disturbance_torque_nm=lean * np.cos(tilt),
        body_names=body_names,
        body_pos_m=body_pos[:n],
        body_quat_wxyz=body_quat[:n],
        events=verdict.events,
        fall_time_s=verdict.fall_time_s,
        settling_time_s=verdict.settling_time_s,
        max_abs_tilt_deg=verdict.max_abs_tilt_deg,
        max_abs_voltage_v=float(np.max(np.abs(applied))) if n else 0.0,
        saturated_fraction=float(np.mean(saturated)) if n else 0.0,
        final_wheel_speed_rad_s=float(wheel_speed[-1]) if n else 0.0,
        energy_j=energy,
        mean_power_w=mean_power,
        peak_current_a=peak_current,
        physics_steps=end.steps * substeps,
        wall_s=wall,
        seed=bike.seed,
        controller_order=order,
        interrupted=interrupted,
        wheel_speed_trend_rad_s2=verdict.wheel_speed_trend_rad_s2,
        drift_time_to_limit_s=verdict.drift_time_to_limit_s,
        wheel_angle_rad=wheel_angle,
        steer_rad=steer,
        lean_ref_rad=lean_ref,
    )
