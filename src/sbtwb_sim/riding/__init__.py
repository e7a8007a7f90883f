"""Riding the steerable bicycle: the ``[ride]`` settings and the steering laws.

:mod:`~sbtwb_sim.riding.settings` holds a scenario's ``[ride]`` table (speed profile, turn,
steering mode, servo); :mod:`~sbtwb_sim.riding.steering` the turn's kinematics (steady steer
angle and lean) and the steering laws the loop applies each sample. Pure numpy: no MuJoCo.
"""

from .settings import RIDE_KEYS, STEERING_MODES, RideSettings
from .steering import RideLaw, lean_for_turn, steer_for_turn

__all__ = [
    "RIDE_KEYS",
    "STEERING_MODES",
    "RideLaw",
    "RideSettings",
    "lean_for_turn",
    "steer_for_turn",
]
