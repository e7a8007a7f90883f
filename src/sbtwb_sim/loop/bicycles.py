"""The MuJoCo side of a batch, as the loop drives it: one model of N bicycles.

The model is built and started by the bicycles' model kind
(:func:`sbtwb_sim.physics.registry.model_kind`, through its ``build``, ``start``, ``reader``,
``park`` and ``state_addresses``). MuJoCo's sensors are read only by the IMU, and only those
the last physics step of a period computed; they never feed the dynamics, so without an IMU they
stay off, and with one they are off for the first ``substeps - 1`` steps of each period (the
same readings, fewer computed).

A voltage MuJoCo calls bad (|U| > ``mjMAXVAL`` or non-finite) is not given to MuJoCo (it would
zero the controls of every bicycle); MuJoCo's warnings ``mjWARN_BADQACC`` and ``mjWARN_BADCTRL``
after a step, and all four at the end, are attributed to a bicycle by the warning's index.
MuJoCo's auto-reset is disabled, so nothing is reset behind the loop's back.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from ..physics.kind import strided
from ..physics.loads import frame_inertial
from ..physics.registry import model_kind
from ..task.schedule import Payload, Schedule
from .plan import LoopPlan

__all__ = ["Bicycles"]

_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS", "mjWARN_BADCTRL")
_MAXVAL_SQ = mujoco.mjMAXVAL**2  # a |ctrl| beyond mjMAXVAL is "bad" to MuJoCo


def _owner(owner: np.ndarray, info: int) -> int:
    """The bicycle that owns a qpos or dof address named by a MuJoCo warning (-1: none)."""
    return int(owner[info]) if 0 <= info < owner.size else -1


class Bicycles:
    """N bicycles in one MuJoCo model, built, started and addressed for the loop.

    Parameters
    ----------
    plan : LoopPlan
        The batch.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The batch's model and its state (at t = 0 after construction).
    read_tilt : callable
        ``(qpos, qvel) -> (theta, theta_dot)`` of every bicycle (the kind's read-out).
    wheel_qpos, wheel_dof : ndarray of int
        Every bicycle's flywheel addresses; ``wheel_angles``, ``wheel_speeds`` the same as
        slices where they are evenly spaced.
    motors : ndarray of int
        Every bicycle's actuator.
    """

    def __init__(self, plan: LoopPlan) -> None:
        kind = model_kind(plan.model)
        configs = plan.configs
        supplies = [b.drive.supply_v for b in plan.bikes]
        model, indices = kind.build([b.params for b in plan.bikes], supplies, configs)
        model.opt.timestep = plan.physics_dt_s
        data = mujoco.MjData(model)
        for bike, ix in zip(plan.bikes, indices, strict=True):
            model.site_pos[ix.imu_site] = (0.0, 0.0, float(bike.sensor.imu_height_m))
        kind.start(model, data, indices, configs)  # at rest, tilted by theta0 (the kind's way)
        imu_rows = np.array([i for i, b in enumerate(plan.bikes) if b.imu], dtype=np.intp)
        self._sensors_off = int(model.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self._sensors_on = int(model.opt.disableflags)
        self._split_step = plan.substeps > 1 and imu_rows.size > 0
        self._substeps = plan.substeps
        if imu_rows.size == 0:
            model.opt.disableflags = self._sensors_off
        mujoco.mj_forward(model, data)
        self.model, self.data, self.indices, self._kind = model, data, indices, kind
        self._ctrl = data.ctrl
        _, _, self.wheel_qpos, self.wheel_dof = kind.state_addresses(indices)
        self.read_tilt = kind.reader(indices)
        self.motors = np.array([ix.motor for ix in indices], dtype=np.intp)
        self.frames = np.array([ix.frame for ix in indices], dtype=np.intp)
        self._frame_inertials = [
            (
                float(model.body_mass[f]),
                model.body_ipos[f].copy(),
                model.body_inertia[f].copy(),
                model.body_iquat[f].copy(),
            )
            for f in self.frames
        ]
        self._address_imus(indices, imu_rows)
        self._address_owners(indices)
        self._frame_com_height = model.body_ipos[self.frames, 2].copy()  # h1 on the hinge
        self.motor_slots, self._frame_slots = strided(self.motors), strided(self.frames)
        self.wheel_angles, self.wheel_speeds = strided(self.wheel_qpos), strided(self.wheel_dof)
        if plan.model == "steer":
            self._address_steering(indices)

    def _address_imus(self, indices: Sequence, imu_rows: np.ndarray) -> None:
        gyro = np.array([ix.gyro for ix in indices], dtype=np.intp)
        accel_y = np.array([ix.accel + 1 for ix in indices], dtype=np.intp)
        accel_z = accel_y + 1
        self._imu_addresses = (
            strided(gyro[imu_rows]),
            strided(accel_y[imu_rows]),
            strided(accel_z[imu_rows]),
        )

    def _address_owners(self, indices: Sequence) -> None:
        """Which bicycle owns each qpos, dof and actuator (for MuJoCo's warnings)."""
        model = self.model
        self._qpos_owner = np.full(model.nq, -1)
        self._dof_owner = np.full(model.nv, -1)
        roots = model.body_rootid
        for i, ix in enumerate(indices):  # every joint of the bicycle's tree
            for j in np.flatnonzero(roots[model.jnt_bodyid] == ix.frame):
                q0, d0 = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
                kind = int(model.jnt_type[j])
                self._qpos_owner[q0 : q0 + {0: 7, 1: 4}.get(kind, 1)] = i  # free, ball, hinge
                self._dof_owner[d0 : d0 + {0: 6, 1: 3}.get(kind, 1)] = i
        self._actuator_owner = {int(m): i for i, m in enumerate(self.motors)}
        warning = self.data.warning
        self.warnings = [warning[int(getattr(mujoco.mjtWarning, w))] for w in _WARNINGS]
        self.bad_qacc, self.bad_ctrl = self.warnings[0], self.warnings[3]
        self.seen_qacc = self.seen_ctrl = 0  # warning counts already attributed

    def _address_steering(self, indices: Sequence) -> None:
        """The steer kind's steering and rear drive (for rides, :mod:`sbtwb_sim.loop.ride`)."""
        from ..physics.steer_kind import steer_addresses

        qpos, dof, servos, drives = steer_addresses(indices)
        self.steer_qpos, self.steer_dof = strided(qpos), strided(dof)
        self.steer_servos, self.drives_ctrl = strided(servos), strided(drives)
        self._steer_servo_ids = servos
        self.rear_dof = strided(np.array([ix.rear_dof for ix in indices], dtype=np.intp))

    def set_steering_servos(self, rides: Sequence) -> None:
        """The steering servos' stiffness, damping and torque limit of each ride's
        ``servo_*`` keys (None: as built)."""
        model = self.model
        for servo, ride in zip(self._steer_servo_ids, rides, strict=True):
            if ride.servo_kp_n_m_rad is not None:
                model.actuator_gainprm[servo, 0] = ride.servo_kp_n_m_rad
                model.actuator_biasprm[servo, 1] = -ride.servo_kp_n_m_rad
            if ride.servo_kv_n_m_s_rad is not None:
                model.actuator_biasprm[servo, 2] = -ride.servo_kv_n_m_s_rad
            if ride.servo_torque_limit_n_m is not None:
                limit = ride.servo_torque_limit_n_m
                model.actuator_forcerange[servo] = (-limit, limit)

    def apply_steer(self, steer_rad: np.ndarray) -> None:
        """The steering servos' targets [rad] (> 0 left) for the next period."""
        self._ctrl[self.steer_servos] = steer_rad

    def apply_speed(self, speed_m_s: np.ndarray, wheel_radius_m: np.ndarray) -> None:
        """The rear drives' target speeds [m/s] (the rear wheels' spin targets v / r)."""
        self._ctrl[self.drives_ctrl] = speed_m_s / wheel_radius_m

    def imu_readings(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """MuJoCo's gyro x and accelerometer y, z of the bicycles with an IMU (noise-free)."""
        sensordata = self.data.sensordata
        gyro, accel_y, accel_z = self._imu_addresses
        return sensordata[gyro], sensordata[accel_y], sensordata[accel_z]

    def apply_voltage(self, applied: np.ndarray, running: np.ndarray) -> np.ndarray | None:
        """Hold the voltages [V] for the next period; returns the runs whose voltage MuJoCo
        calls bad (given 0 V instead), or None when there are none."""
        applied_sq = applied.dot(applied)
        if not applied_sq <= _MAXVAL_SQ:  # MuJoCo would flag it and zero every bicycle's ctrl
            bad = running & ~(np.abs(applied) <= mujoco.mjMAXVAL)
            self._ctrl[self.motor_slots] = np.where(bad, 0.0, applied)
            return bad
        self._ctrl[self.motor_slots] = applied
        return None

    def push(self, force: np.ndarray, moment: np.ndarray, tilt: np.ndarray) -> None:
        """Lateral forces [N] on the frames, with their moments [N m] about the contact line,
        as forces and couples at the frames' centres of mass (tilted by theta [rad])."""
        xfrc = self.data.xfrc_applied
        xfrc[self._frame_slots, 1] = force
        xfrc[self._frame_slots, 3] = (force * self._frame_com_height - moment) * np.cos(tilt)

    def unpush(self) -> None:
        """No lateral force on any frame."""
        xfrc = self.data.xfrc_applied
        xfrc[self._frame_slots, 1] = 0.0
        xfrc[self._frame_slots, 3] = 0.0

    def carry(self, payloads: Sequence[tuple[int, Payload]]) -> None:
        """Each listed frame with its payload as one rigid body (the frame's inertial)."""
        model = self.model
        mass, centre, inertia, orientation = (
            model.body_mass, model.body_ipos, model.body_inertia, model.body_iquat
        )  # fmt: skip
        for i, payload in payloads:
            frame = self.frames[i]
            mass[frame], centre[frame], inertia[frame], orientation[frame] = frame_inertial(
                self._frame_inertials[i], payload
            )

    def park(self, rows: np.ndarray) -> None:
        """These bicycles at rest upright, unpowered, unpushed."""
        self._kind.park(self.model, self.data, self.indices, rows)
        self.data.ctrl[self.motors[rows]] = 0.0
        self.data.xfrc_applied[self.frames[rows]] = 0.0

    def adopt(self, src: mujoco.MjData, rows: np.ndarray) -> None:
        """Take the state of the bicycles ``rows`` (a boolean mask) from ``src``, the data of a
        batch of the same structure: positions, velocities, actuator states and controls, the
        solver's warm start and the applied forces; the other bicycles keep theirs."""
        dst, model = self.data, self.model
        owners = np.flatnonzero(rows)
        q, d = np.isin(self._qpos_owner, owners), np.isin(self._dof_owner, owners)
        dst.qpos[q], dst.qvel[d] = src.qpos[q], src.qvel[d]
        dst.qacc_warmstart[d] = src.qacc_warmstart[d]
        motors = self.motors[rows]
        dst.ctrl[motors] = src.ctrl[motors]
        acts = model.actuator_actadr[motors]
        dst.act[acts[acts >= 0]] = src.act[acts[acts >= 0]]
        bodies = np.isin(model.body_rootid, self.frames[rows])
        dst.xfrc_applied[bodies] = src.xfrc_applied[bodies]

    def restart(self, rows: np.ndarray, configs: Sequence) -> mujoco.MjData:
        """Put the bicycles ``rows`` (a boolean mask; ``configs`` one per selected row) at their
        start, as a new batch would start them (the kind's ``start`` on fresh data, taken over
        by :meth:`adopt`); returns that fresh data."""
        fresh = mujoco.MjData(self.model)
        picked = [self.indices[i] for i in np.flatnonzero(rows)]
        self._kind.start(self.model, fresh, picked, list(configs))
        mujoco.mj_forward(self.model, fresh)
        self.adopt(fresh, rows)
        return fresh

    def step(self) -> None:
        """One loop period of physics (MuJoCo's sensors on for its last step only)."""
        if self._split_step:
            model, data = self.model, self.data
            model.opt.disableflags = self._sensors_off
            mujoco.mj_step(model, data, self._substeps - 1)
            model.opt.disableflags = self._sensors_on
            mujoco.mj_step(model, data, 1)
        else:
            mujoco.mj_step(self.model, self.data, self._substeps)

    def new_faults(self) -> list[tuple[int, str]]:
        """MuJoCo's BADQACC and BADCTRL warnings since the last call: ``(bicycle, label)`` (the
        bicycle -1 when nobody owns the warning's index)."""
        faults = []
        for warning, seen, label in (
            (self.bad_qacc, self.seen_qacc, "mjWARN_BADQACC"),
            (self.bad_ctrl, self.seen_ctrl, "mjWARN_BADCTRL"),
        ):
            if warning.number > seen:
                info = int(warning.lastinfo)
                if label == "mjWARN_BADCTRL":
                    faults.append((self._actuator_owner.get(info, -1), label))
                else:
                    faults.append((_owner(self._dof_owner, info), label))
        self.seen_qacc, self.seen_ctrl = self.bad_qacc.number, self.bad_ctrl.number
        return faults

    def all_faults(self) -> list[tuple[int, str]]:
        """Every kind of MuJoCo warning raised in the run: ``(bicycle, label)`` (-1: nobody)."""
        faults = []
        owners = (self._dof_owner, self._dof_owner, self._qpos_owner, None)
        for warning, label, owner in zip(self.warnings, _WARNINGS, owners, strict=True):
            if warning.number:
                info = int(warning.lastinfo)
                if owner is None:
                    faults.append((self._actuator_owner.get(info, -1), label))
                else:
                    faults.append((_owner(owner, info), label))
        return faults

    def poses(
        self, qpos_log: np.ndarray, count: int, schedules: Sequence[Schedule], enabled: bool
    ) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Body names and world poses of every bicycle at the first ``count`` recorded samples.

        MuJoCo's kinematics of the batch's own model at each recorded ``qpos``, plus the
        ``payload`` (last), which rides on the frame: at the frame's pose moved by the
        payload's centre in the frame as scheduled (the frame's origin while there is none), as
        the picture's ``payload`` body would be. Returns arrays of shape (samples, N, bodies, 3
        and 4) (bodies: those of one bicycle, the world excluded, in model order, then the
        payload); empty along the bodies when not ``enabled``.
        """
        model, indices, size = self.model, self.indices, len(self.indices)
        roots = model.body_rootid
        per = np.array([np.flatnonzero(roots == ix.frame) for ix in indices], dtype=np.intp)
        prefix = indices[0].prefix
        names = [model.body(int(j)).name[len(prefix) :] for j in per[0]] + ["payload"]
        if not enabled or count == 0:
            return names, np.zeros((count, size, 0, 3)), np.zeros((count, size, 0, 4))
        data = mujoco.MjData(model)
        bodies = per.shape[1]
        frames = self.frames
        centre = np.zeros((count, size, 3))  # the payload's centre in its frame, as scheduled
        for i, schedule in enumerate(schedules):
            for k, load in sorted(schedule.payload.items()):
                if k < count:
                    centre[k:, i] = load[1]
        pos = np.empty((count, size, bodies + 1, 3))
        quat = np.empty((count, size, bodies + 1, 4))
        for k in range(count):
            data.qpos[:] = qpos_log[k]
            mujoco.mj_kinematics(model, data)
            pos[k, :, :bodies] = data.xpos[per]
            quat[k, :, :bodies] = data.xquat[per]
            frame_rot = data.xmat[frames].reshape(-1, 3, 3)
            pos[k, :, bodies] = data.xpos[frames] + np.einsum("nij,nj->ni", frame_rot, centre[k])
            quat[k, :, bodies] = data.xquat[frames]
        return names, pos, quat
