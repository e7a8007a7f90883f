"""The batched kernel: N bicycles of one model under one discretised controller.

It composes the physics (:class:`~sbtwb_sim.loop.bicycles.Bicycles`, built by the model kind),
the controller bank and the sensor bank (:mod:`~sbtwb_sim.loop.bank`), the drivers
(:class:`~sbtwb_sim.physics.drive.DriveBank`), the task (the schedule and the termination,
:mod:`sbtwb_sim.task`) and an observer (:class:`~sbtwb_sim.loop.observer.Progress`). One loop
sample k (time ``t_k = k T``), for every bicycle still running:

1. read the true state at ``t_k``; a non-finite theta ends that run (``diverged``);
2. the voltage bounds of this sample (the drive's supply and current window);
3. measure (the ideal sensor, or the IMU and the encoder) and run the controller: ``u_k`` and
   the state update with anti-windup inside; a non-finite ``u_k`` ends the run (``diverged``);
4. the applied voltage is ``u_k`` or, with ``delay_samples = 1``, ``u_{k-1}`` (0 at k = 0),
   clipped to this sample's bounds, held for the whole period (a voltage MuJoCo calls bad ends
   the run, ``diverged``);
5. disturbances: the lateral force of every active push and wind on the frame (updated with
   theta each sample), and the payload changes of this sample;
6. record; ``|theta| > fall_limit_deg`` ends the run (``fell``); after a run's last sample its
   bicycle is put at rest upright with zero voltage and no force, so it changes nothing any
   more; if any run goes on, one period of physics and a check of MuJoCo's warnings.

The results are built once, in one place, whether the runs completed or Ctrl-C stopped them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import control
import mujoco
import numpy as np

from ..discrete import BatchController, ControllerImplementation, SingleAdapter
from ..physics.drive import DriveBank
from ..task.result import RunResult
from ..task.schedule import BatchSchedule
from ..task.termination import Termination
from .bank import SensorBank, controller_bank
from .bicycles import Bicycles
from .observer import Progress
from .plan import LoopPlan
from .records import Records
from .result import run_result

__all__ = ["SimulationInterrupted", "run_kernel"]

_BAD_CTRL = "MuJoCo warning mjWARN_BADCTRL (control beyond 1e10)"


class SimulationInterrupted(Exception):
    """Ctrl-C during a simulation; ``partial`` holds the (first) run up to the interruption.

    Attributes
    ----------
    partial : RunResult
        Every sample completed before the interruption, judged by the same rules
        (``interrupted`` is True).
    partials : list of RunResult
        The same for every run of the batch (in order; for a single run just ``[partial]``).
    """

    def __init__(self, partial: RunResult, partials: list[RunResult] | None = None) -> None:
        t_end = float(partial.time_s[-1]) if partial.time_s.size else 0.0
        super().__init__(f"simulation interrupted at t = {t_end:.3f} s")
        self.partial = partial
        self.partials = partials if partials is not None else [partial]


@dataclass
class _Loop:
    """The parts of one kernel call."""

    plan: LoopPlan
    physics: Bicycles
    controllers: BatchController | SingleAdapter
    sensors: SensorBank
    drives: DriveBank
    schedule: BatchSchedule
    task: Termination
    records: Records
    observer: Progress
    delayed: np.ndarray  # the bicycles whose command is applied one sample late

    def finish(self, rows: np.ndarray, count: int, steps: int) -> None:
        """End these runs (``count`` samples recorded, ``steps`` periods stepped); their
        bicycles at rest upright, unpowered, unpushed, their controllers at rest."""
        self.task.end(rows, count, steps)
        self.physics.park(rows)
        self.controllers.reset_rows(rows)

    def stop(self, bad: np.ndarray, reason: str, count: int, steps: int) -> bool:
        """End the runs still going among ``bad`` as diverged; whether there were any."""
        rows = self.task.running & bad
        if not rows.any():
            return False
        self.task.diverge(rows, reason)
        self.finish(rows, count, steps)
        return True

    def stop_on_warnings(self, k: int) -> bool:
        """End the runs MuJoCo's new warnings name (after the step of sample k); whether no
        run goes on."""
        for owner, label in self.physics.new_faults():
            rows = self.task.suspects(owner)
            self.task.diverge(rows, f"MuJoCo warning {label}")
            self.finish(rows, k + 1, k + 1)
        return not self.task.running.any()


def _compose(
    plan: LoopPlan,
    controller: control.StateSpace | None,
    implementation: ControllerImplementation | None,
    progress: Progress,
    record_poses: bool,
) -> _Loop:
    controllers = controller_bank(plan, controller, implementation)
    physics = Bicycles(plan)
    sensors = SensorBank(plan, tuple(controllers.inputs), physics.wheel_qpos, physics.wheel_dof)
    samples, size = plan.samples, len(plan.bikes)
    return _Loop(
        plan=plan,
        physics=physics,
        controllers=controllers,
        sensors=sensors,
        drives=DriveBank([b.drive for b in plan.bikes]),
        schedule=BatchSchedule([b.schedule for b in plan.bikes], samples),
        task=Termination(
            [b.samples - 1 for b in plan.bikes], np.array([b.fall_limit_rad for b in plan.bikes])
        ),
        records=Records(samples, size, physics.model.nq, record_poses),
        observer=progress,
        delayed=np.array([b.delayed for b in plan.bikes]),
    )


def _advance(loop: _Loop) -> tuple[int, bool]:
    """The loop over the samples (module docstring) until every run has ended or Ctrl-C: the
    samples recorded for the runs still going, and whether Ctrl-C stopped it."""
    physics, task, schedule, observer = loop.physics, loop.task, loop.schedule, loop.observer
    qpos, qvel = physics.data.qpos, physics.data.qvel
    read_tilt, step = physics.read_tilt, physics.step
    wheel_angles, wheel_speeds = physics.wheel_angles, physics.wheel_speeds
    sensors, control_step, drives = loop.sensors, loop.controllers.step, loop.drives
    apply_voltage, write, any_force = physics.apply_voltage, loop.records.write, schedule.any_force
    any_imu, tilt_only = sensors.any_imu, sensors.inputs == ("tilt_error",)
    running, delayed, fall_sq = task.running, loop.delayed, task.fall_sq
    limited = drives.current_limited
    any_delay, previous = bool(delayed.any()), np.zeros(running.size)
    lo, hi = drives.supply_bounds()
    signals = np.zeros((running.size, len(sensors.inputs)))
    bad_qacc, bad_ctrl, pushed, recorded = physics.bad_qacc, physics.bad_ctrl, False, 0
    try:
        for k in range(loop.plan.samples):
            tilt, tilt_rate = read_tilt(qpos, qvel)
            tilt_sq = tilt.dot(tilt)  # below fall_sq: nobody fell; finite: every theta is finite
            if not tilt_sq < math.inf and loop.stop(~np.isfinite(tilt), "non-finite tilt", k, k):
                if not running.any():
                    break
                tilt, tilt_rate = read_tilt(qpos, qvel)
                tilt_sq = tilt.dot(tilt)
            measured = tilt
            if any_imu:
                measured = sensors.tilt(k, tilt, physics.imu_readings(), running, task.all_running)
            if limited:
                lo, hi = drives.bounds(qvel[physics.wheel_dof])
            if tilt_only:
                signals[:, 0] = -measured
            else:
                sensors.fill(signals, k, measured, tilt_rate, qpos, qvel)
            command, clipped = control_step(signals, lo, hi)
            command_sq = command.dot(command)  # inf or nan when some command is not finite
            if command_sq - command_sq != 0.0 and loop.stop(
                ~np.isfinite(command), "non-finite controller output", k, k
            ):
                if not running.any():
                    break
                command, clipped = np.where(running, command, 0.0), np.where(running, clipped, 0.0)
            if any_delay:
                held = np.where(delayed, previous, command)
                previous = command
                applied = np.minimum(np.maximum(held, lo), hi)
            else:
                held, applied = command, clipped
            if not task.all_running:
                applied = np.where(running, applied, 0.0)
            bad_voltage = apply_voltage(applied, running)
            if any_force[k]:
                pushed = _push(loop, k, tilt)
            elif pushed:
                physics.unpush()
                pushed = False
            if k in schedule.payload_at:
                physics.carry(schedule.payload_at[k])
            wheel = qpos[wheel_angles], qvel[wheel_speeds]
            write(k, qpos, tilt, tilt_rate, *wheel, command, measured, applied, held)
            if not tilt_sq < fall_sq and (fallen := task.fallen(tilt)) is not None:
                loop.finish(fallen, k + 1, k)
            if bad_voltage is not None and bad_voltage.any():
                task.diverge(bad_voltage, _BAD_CTRL)
                loop.finish(bad_voltage, k + 1, k + 1)
            if k == task.next_end:
                loop.finish(task.due(k), k + 1, k)
            recorded = k + 1
            if not task.all_running and not running.any():
                break
            step()
            if bad_qacc.number > physics.seen_qacc or bad_ctrl.number > physics.seen_ctrl:
                if loop.stop_on_warnings(k):
                    break
            if k >= observer.next_sample:
                observer.sample(k)
    except KeyboardInterrupt:
        return recorded, True
    return recorded, False


def _push(loop: _Loop, k: int, tilt: np.ndarray) -> bool:
    """The lateral forces of sample k on the frames of the runs still going; True."""
    task, schedule = loop.task, loop.schedule
    force, moment = schedule.force[k], schedule.moment[k]
    if not task.all_running:  # a finished run's bicycle stays unpushed (exactly +0.0)
        running = task.running
        force, moment = np.where(running, force, 0.0), np.where(running, moment, 0.0)
    loop.physics.push(force, moment, tilt)
    return True


def _results(loop: _Loop, name: str, wall: float, interrupted: bool) -> list[RunResult]:
    """Every run's result (the loop has ended, or was interrupted)."""
    task, plan = loop.task, loop.plan
    count = max(end.count for end in task.ends)
    names, pos, quat = loop.physics.poses(
        loop.records.qpos, count, [b.schedule for b in plan.bikes], loop.records.poses
    )
    rows = loop.records.by_bicycle()
    return [
        run_result(
            bike,
            end,
            tuple(r[i] for r in rows),
            (names, pos[:, i], quat[:, i]),
            name=name,
            order=loop.controllers.order,
            period=plan.period_s,
            substeps=plan.substeps,
            wall=wall,
            interrupted=interrupted,
        )
        for i, (bike, end) in enumerate(zip(plan.bikes, task.ends, strict=True))
    ]


def run_kernel(
    plan: LoopPlan,
    controller: control.StateSpace | None,
    name: str,
    *,
    implementation: ControllerImplementation | None = None,
    progress: Progress | None = None,
    record_poses: bool = True,
) -> list[RunResult]:
    """Simulate the bicycles of one plan (module docstring); one result per bicycle.

    Raises
    ------
    InputError
        A controller the loop cannot run.
    SimulationInterrupted
        On KeyboardInterrupt, with every run's result so far.
    """
    observer = progress if progress is not None else Progress(None, plan.samples)
    loop = _compose(plan, controller, implementation, observer, record_poses)
    messages: list[str] = []  # MuJoCo's warnings, caught instead of written to MUJOCO_LOG.TXT
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    t_wall = time.perf_counter()
    try:
        recorded, interrupted = _advance(loop)
    finally:
        mujoco.set_mju_user_warning(previous_handler)
    wall = time.perf_counter() - t_wall
    if interrupted:  # the runs still going: what they recorded so far
        loop.task.interrupt(recorded)
        results = _results(loop, name, wall, True)
        raise SimulationInterrupted(results[0], results)
    for owner, label in loop.physics.all_faults():
        loop.task.late_divergence(owner, f"MuJoCo warning {label}")
    if messages:
        loop.task.explain(messages[0])
    observer.finished()
    return _results(loop, name, wall / len(plan.bikes), False)
