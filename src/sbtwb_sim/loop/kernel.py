"""The batched kernel: N bicycles of one model under one discretised controller.

It composes the physics (:class:`~sbtwb_sim.loop.bicycles.Bicycles`, built by the model kind),
the controller bank and the sensor bank (:mod:`~sbtwb_sim.loop.bank`), the drivers
(:class:`~sbtwb_sim.physics.drive.DriveBank`), the task (the schedule and the termination,
:mod:`sbtwb_sim.task`) and an observer (:class:`~sbtwb_sim.loop.observer.Progress`). One loop
sample k (time ``t_k = k T``), for every bicycle still running:

1. read the true state at ``t_k``; a non-finite theta ends that run (``diverged``);
2. the voltage bounds of this sample (the drive's supply and current window);
3. measure (the ideal sensor, or the IMU and the encoder, through the run's sensor faults; the
   readings aged by the sensor delay and jitter, missed samples holding the last ones,
   :class:`~sbtwb_sim.sensors.ReadingPath`) and run the controller: ``u_k`` and the state
   update with anti-windup inside; a non-finite ``u_k`` ends the run (``diverged``);
4. the applied voltage is ``u_k`` or, with ``delay_samples = 1``, ``u_{k-1}`` (0 at k = 0),
   clipped to this sample's bounds (the supply, a battery's full-duty voltage, a sag, the
   current window), through the driver's dead band and PWM, held for the whole period (a
   voltage MuJoCo calls bad ends the run, ``diverged``); a battery's charge is drawn;
5. disturbances: the lateral force of every active push and wind on the frame (updated with
   theta each sample), and the payload changes of this sample;
6. record; ``|theta| > fall_limit_deg`` ends the run (``fell``); after a run's last sample its
   bicycle is put at rest upright with zero voltage and no force, so it changes nothing any
   more; if any run goes on, one period of physics and a check of MuJoCo's warnings.

One sample is :class:`Stepper` (``measure`` does 1-3 up to the controller, ``actuate`` the
rest): :func:`run_kernel` drives it with the controller bank, :func:`open_loop` gives it to a
caller that computes the command itself (the Gymnasium environment, :mod:`sbtwb_sim.envs`).

On a ride of the steer kind (:mod:`~sbtwb_sim.loop.ride`), step 3 also reads the steering and
the speed and subtracts the lean reference from the tilt the controller sees, step 4 scales the
command by the flywheel's share, and after the voltage the steer and drive targets are set.

The results are built once, in one place, whether the runs completed or Ctrl-C stopped them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import control
import mujoco
import numpy as np

from ..controllers import SIGNALS
from ..discrete import BatchController, ControllerImplementation, SingleAdapter
from ..errors import InputError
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
from .ride import RideLoop, ride_loop

__all__ = ["SimulationInterrupted", "Stepper", "open_loop", "run_kernel", "stepper_results"]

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
    controllers: BatchController | SingleAdapter | None  # None: the caller computes u
    sensors: SensorBank
    drives: DriveBank
    schedule: BatchSchedule
    task: Termination
    records: Records
    observer: Progress
    delayed: np.ndarray  # the bicycles whose command is applied one sample late
    ride: RideLoop | None = None  # the steer kind's ride (loop/ride.py), None: no ride

    def finish(self, rows: np.ndarray, count: int, steps: int) -> None:
        """End these runs (``count`` samples recorded, ``steps`` periods stepped); their
        bicycles at rest upright, unpowered, unpushed, their controllers at rest."""
        self.task.end(rows, count, steps)
        self.physics.park(rows)
        if self.controllers is not None:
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
    return _parts(plan, controllers, tuple(controllers.inputs), progress, record_poses)


def _parts(
    plan: LoopPlan,
    controllers: BatchController | SingleAdapter | None,
    inputs: tuple[str, ...],
    progress: Progress,
    record_poses: bool,
) -> _Loop:
    physics = Bicycles(plan)
    sensors = SensorBank(plan, inputs, physics.wheel_qpos, physics.wheel_dof)
    samples, size = plan.samples, len(plan.bikes)
    ride = ride_loop(plan, physics)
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
        ride=ride,
    )


class _NoRecords(Records):
    """Records that keep nothing (an open loop whose caller needs no results)."""

    def __init__(self, size: int, nq: int) -> None:
        super().__init__(0, size, nq, False)

    def write(self, *args: object) -> None:
        """Keep nothing."""

    def write_ride(self, *args: object) -> None:
        """Keep nothing (a ride's columns)."""


def open_loop(
    plan: LoopPlan, inputs: tuple[str, ...], record_poses: bool = False, record: bool = True
) -> Stepper:
    """The loop of a plan without a controller: a :class:`Stepper` whose ``measure`` fills the
    signals ``inputs`` (names of :data:`sbtwb_sim.controllers.SIGNALS`) and whose commands come
    from the caller (no anti-windup: whoever computes the command is the controller);
    ``record_poses`` keeps what :func:`stepper_results` needs for the body poses, ``record``
    False keeps no records at all (no results)."""
    for signal in inputs:
        if signal not in SIGNALS:
            raise InputError(
                f"unknown signal (known: {', '.join(SIGNALS)})", key="inputs", value=signal
            )
    loop = _parts(plan, None, inputs, Progress(None, plan.samples), record_poses)
    if not record:
        loop.records = _NoRecords(len(plan.bikes), loop.physics.model.nq)
    return Stepper(loop)


class Stepper:
    """The loop, one sample at a time (module docstring), for whoever computes the command.

    ``measure(k)`` does steps 1-3 up to the controller: the true state, this sample's voltage
    bounds (``lo``, ``hi``) and the measured signals (``signals``, the columns of the sensor
    bank's inputs); ``actuate(k, command, clipped)`` does the rest of the sample (4-6) with the
    command ``u_k`` [V] and ``clip(u_k, lo, hi)`` [V] of every bicycle. :func:`run_kernel`
    drives it with the controller bank; the Gymnasium environment with a policy's command.

    Parameters
    ----------
    loop : _Loop
        The parts of one kernel call, at t = 0.

    Attributes
    ----------
    signals : ndarray, shape (N, inputs)
        The measured signals of the last ``measure``.
    lo, hi : ndarray, shape (N,)
        That sample's voltage bounds [V].
    tilt, tilt_rate, measured : ndarray, shape (N,)
        That sample's true theta [rad], theta_dot [rad/s] (gyro reading with the IMU) and
        measured theta [rad].
    applied : ndarray, shape (N,)
        The voltages [V] the last ``actuate`` applied (0 for finished runs).
    recorded : int
        Samples recorded so far for the runs still going.
    """

    def __init__(self, loop: _Loop) -> None:
        physics, task, sensors = loop.physics, loop.task, loop.sensors
        self.loop, self.physics, self.task, self.sensors = loop, physics, task, sensors
        self.schedule, self.drives = loop.schedule, loop.drives
        self.qpos, self.qvel = physics.data.qpos, physics.data.qvel
        self._wheel = physics.wheel_angles, physics.wheel_speeds
        self.running, self.delayed = task.running, loop.delayed
        self._tilt_only = sensors.inputs == ("tilt_error",)
        self._any_delay = bool(loop.delayed.any())
        self.previous = np.zeros(self.running.size)  # u_{k-1} of the delayed bicycles
        self.lo, self.hi = loop.drives.supply_bounds()
        self.signals = np.zeros((self.running.size, len(sensors.inputs)))
        self.tilt = self.tilt_rate = self.measured = np.zeros(self.running.size)
        self.applied = np.zeros(self.running.size)
        self._tilt_sq, self._pushed, self.recorded = 0.0, False, 0
        self._faults = sensors.faults
        self._dynamic_supply = loop.drives.any_battery or self._faults.any_sag
        self._period = loop.plan.period_s
        self.ride = loop.ride  # the steer kind's ride: lean reference, steering, speed
        if self.ride is not None:
            loop.records.keep_ride()

    def clip(self, command: np.ndarray) -> np.ndarray:
        """The commands [V] clipped to this sample's bounds."""
        return np.minimum(np.maximum(command, self.lo), self.hi)

    def measure(self, k: int) -> bool:
        """Steps 1-3 of sample k up to the controller; whether some run goes on."""
        loop, task, physics, qpos, qvel = self.loop, self.task, self.physics, self.qpos, self.qvel
        tilt, tilt_rate = physics.read_tilt(qpos, qvel)
        tilt_sq = tilt.dot(tilt)  # below fall_sq: nobody fell; finite: every theta is finite
        if not tilt_sq < math.inf and loop.stop(~np.isfinite(tilt), "non-finite tilt", k, k):
            if not self.running.any():
                return False
            tilt, tilt_rate = physics.read_tilt(qpos, qvel)
            tilt_sq = tilt.dot(tilt)
        measured = tilt
        sensors = self.sensors
        if sensors.any_imu:
            measured = sensors.tilt(k, tilt, physics.imu_readings(), self.running, task.all_running)
        rate_seen = tilt_rate
        if sensors.sensor_faults:
            measured, rate_seen = sensors.ideal_faults(k, measured, tilt_rate)
        if self._dynamic_supply:
            cap = self._faults.supply_cap[k] if self._faults.any_sag else None
            self.lo, self.hi = self.drives.bounds_at(qvel[physics.wheel_dof], cap)
        elif self.drives.current_limited:
            self.lo, self.hi = self.drives.bounds(qvel[physics.wheel_dof])
        seen = measured  # the tilt the controller sees: theta - theta_ref when riding
        if self.ride is not None:
            seen = measured - self.ride.measure(k, qpos, qvel)
            if loop.controllers is not None and self.ride.engaged.any():
                loop.controllers.reset_rows(self.ride.engaged)
        if self._tilt_only:
            self.signals[:, 0] = -seen
        else:
            sensors.fill(self.signals, k, seen, rate_seen, qpos, qvel)
        if sensors.path is not None:
            sensors.path(
                k, self.signals, self._faults.missed[k] if self._faults.any_missed else None
            )
        self.tilt, self.tilt_rate, self.measured, self._tilt_sq = tilt, tilt_rate, measured, tilt_sq
        return True

    def actuate(self, k: int, command: np.ndarray, clipped: np.ndarray) -> bool:
        """Steps 4-6 of sample k with the commands u_k and clip(u_k, lo, hi) [V]: the rest of
        the sample and one period of physics; whether some run goes on."""
        loop, task, physics, running = self.loop, self.task, self.physics, self.running
        command_sq = command.dot(command)  # inf or nan when some command is not finite
        if command_sq - command_sq != 0.0 and loop.stop(
            ~np.isfinite(command), "non-finite controller output", k, k
        ):
            if not running.any():
                return False
            command, clipped = np.where(running, command, 0.0), np.where(running, clipped, 0.0)
        if self.ride is not None:  # the flywheel's share of the command
            command = command * self.ride.share
            clipped = self.clip(command)
        if self._any_delay:
            held = np.where(self.delayed, self.previous, command)
            self.previous = command
            applied = np.minimum(np.maximum(held, self.lo), self.hi)
        else:
            held, applied = command, clipped
        drives = self.drives
        if drives.shaped:  # the dead band and the PWM; "clipped" stays the bounds' doing
            shaped = drives.shape(applied)
            held = np.where(applied == held, shaped, held)
            applied = shaped
        if not task.all_running:
            applied = np.where(running, applied, 0.0)
        bad_voltage = physics.apply_voltage(applied, running)
        if drives.any_battery:
            drives.draw(applied, self.qvel[physics.wheel_dof], self._period)
        self.applied = applied
        if self.ride is not None:
            self.ride.actuate(k, self.measured, self.tilt_rate, running)
            loop.records.write_ride(k, self.ride.steer, self.ride.lean_ref)
        self._disturb(k)
        qpos, tilt = self.qpos, self.tilt
        wheel = qpos[self._wheel[0]], self.qvel[self._wheel[1]]
        loop.records.write(
            k, qpos, tilt, self.tilt_rate, *wheel, command, self.measured, applied, held
        )
        if not self._tilt_sq < task.fall_sq and (fallen := task.fallen(tilt)) is not None:
            loop.finish(fallen, k + 1, k)
        if bad_voltage is not None and bad_voltage.any():
            task.diverge(bad_voltage, _BAD_CTRL)
            loop.finish(bad_voltage, k + 1, k + 1)
        if k == task.next_end:
            loop.finish(task.due(k), k + 1, k)
        self.recorded = k + 1
        if not task.all_running and not running.any():
            return False
        physics.step()
        if (
            physics.bad_qacc.number > physics.seen_qacc
            or physics.bad_ctrl.number > physics.seen_ctrl
        ):
            return not loop.stop_on_warnings(k)
        return True

    def _disturb(self, k: int) -> None:
        """The pushes and winds of sample k on the frames, and its payload changes."""
        schedule = self.schedule
        if schedule.any_force[k]:
            self._pushed = _push(self.loop, k, self.tilt)
        elif self._pushed:
            self.physics.unpush()
            self._pushed = False
        if k in schedule.payload_at:
            self.physics.carry(schedule.payload_at[k])


def _advance(loop: _Loop) -> tuple[int, bool]:
    """The loop over the samples (module docstring) until every run has ended or Ctrl-C: the
    samples recorded for the runs still going, and whether Ctrl-C stopped it."""
    stepper, observer, controllers = Stepper(loop), loop.observer, loop.controllers
    assert controllers is not None
    measure, actuate, control_step = stepper.measure, stepper.actuate, controllers.step
    try:
        for k in range(loop.plan.samples):
            if not measure(k):
                break
            command, clipped = control_step(stepper.signals, stepper.lo, stepper.hi)
            if not actuate(k, command, clipped):
                break
            if k >= observer.next_sample:
                observer.sample(k)
    except KeyboardInterrupt:
        return stepper.recorded, True
    return stepper.recorded, False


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
    ride_rows = loop.records.ride_by_bicycle()
    return [
        run_result(
            bike,
            end,
            tuple(r[i] for r in rows),
            (names, pos[:, i], quat[:, i]),
            name=name,
            order=loop.controllers.order if loop.controllers is not None else 0,
            period=plan.period_s,
            substeps=plan.substeps,
            wall=wall,
            interrupted=interrupted,
            ride=None if ride_rows is None else (ride_rows[0][i], ride_rows[1][i]),
        )
        for i, (bike, end) in enumerate(zip(plan.bikes, task.ends, strict=True))
    ]


def stepper_results(stepper: Stepper, name: str) -> list[RunResult]:
    """The runs of an open loop's bicycles as results (the samples recorded so far; the runs
    still going end there), judged by the same rules as :func:`run_kernel`'s."""
    loop = stepper.loop
    loop.task.interrupt(stepper.recorded)
    return _results(loop, name, 0.0, False)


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
