"""The loop's side of a ride (:mod:`sbtwb_sim.riding`): what the steer kind's bicycles are
told each sample besides the flywheel's voltage.

At sample k (time t_k), for a plan of the ``steer`` kind whose configs ride
(:attr:`~sbtwb_sim.riding.settings.RideSettings.active`): the rear drive's target speed of the
speed profile, the lean reference theta_ref of the turn (the controllers see theta - theta_ref
in place of theta), the steer command (the turn's steer angle plus the steering law's share of
steer-into-the-fall), and the flywheel's share of the controller's voltage. The forward speed
the law reads is the rear wheel's spin times its radius (rolling); the steer angle and rate are
the ``steer`` hinge's. A finished run's bicycle gets steer 0 and speed 0 (it is parked).
"""

from __future__ import annotations

import numpy as np

from ..physics.registry import model_kind
from ..riding.steering import RideLaw
from .bicycles import Bicycles
from .plan import LoopPlan

__all__ = ["RideLoop", "ride_loop"]


class RideLoop:
    """The ride of a batch's bicycles (module docstring).

    Parameters
    ----------
    plan : LoopPlan
        The batch (model kind ``steer``).
    physics : Bicycles
        Its bicycles, started (their steering addressed: ``physics.steer_qpos`` ...).

    Attributes
    ----------
    lean_ref, steer, steer_rate, speed, target_speed, share, steering : ndarray, shape (N,)
        This sample's lean reference [rad], steer angle [rad] and rate [rad/s], forward speed
        and the drive's target [m/s], the flywheel's share of the voltage (0 or 1) and the
        steering law's share (0 or 1).
    engaged : ndarray of bool, shape (N,)
        The bicycles whose flywheel controller takes over at this sample (the loop restarts
        its state from rest).
    """

    def __init__(self, plan: LoopPlan, physics: Bicycles) -> None:
        configs = plan.configs
        self.period, self.physics = plan.period_s, physics
        self.radius = np.array([c.wheels.wheel_radius_m for c in configs])
        physics.set_steering_servos([c.ride for c in configs])
        data, model = physics.data, physics.model
        heights = data.subtree_com[physics.frames, 2].copy()
        geometry = model_kind("steer").geometry  # type: ignore[attr-defined]
        self.law = RideLaw(
            [c.ride for c in configs],
            [c.wheels.forward_speed_m_s for c in configs],
            [c.wheels.wheelbase_m for c in configs],
            heights,
            geometry.axis_tilt_rad,
            float(-model.opt.gravity[2]),
        )
        size = len(configs)
        self.lean_ref, self.share, self.steering = np.zeros(size), np.ones(size), np.zeros(size)
        self.engaged = np.zeros(size, dtype=bool)
        self.steer, self.steer_rate = np.zeros(size), np.zeros(size)
        self.speed, self.target_speed = np.zeros(size), self.law.v0.copy()

    def measure(self, k: int, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Read the steering and the speed at sample k; the lean reference [rad]."""
        physics = self.physics
        self.steer, self.steer_rate = qpos[physics.steer_qpos], qvel[physics.steer_dof]
        self.speed = qvel[physics.rear_dof] * self.radius
        t = k * self.period
        self.target_speed = self.law.speed(t)
        wheel_speed = qvel[physics.wheel_speeds]
        self.lean_ref = self.law.lean_reference(t, self.target_speed, wheel_speed)
        share = self.law.flywheel_share(self.speed)
        self.engaged = share > self.share  # the flywheel takes over: its controller from rest
        self.share, self.steering = share, 1.0 - share
        return self.lean_ref

    def actuate(self, k: int, lean: np.ndarray, lean_rate: np.ndarray, running: np.ndarray) -> None:
        """The steer command and the drive's target of sample k, from the measured lean [rad]
        and its rate [rad/s] (after :meth:`measure`)."""
        steer = self.law.steer(
            k * self.period, lean - self.lean_ref, lean_rate, self.speed, self.steering
        )
        physics = self.physics
        physics.apply_steer(np.where(running, steer, 0.0))
        physics.apply_speed(np.where(running, self.target_speed, 0.0), self.radius)


def ride_loop(plan: LoopPlan, physics: Bicycles) -> RideLoop | None:
    """The ride of a plan, or None when it has none (not the steer kind, or no config rides:
    the loop then does exactly what it did without rides)."""
    if plan.model != "steer" or not any(c.ride.active for c in plan.configs):
        return None
    return RideLoop(plan, physics)
