"""Moved to :mod:`sbtwb_sim.physics.wheel_parameters`; this name re-exports it until the merge."""

from ..physics.wheel_parameters import OPERATING, WheelParameters

__all__ = ["OPERATING", "WheelParameters"]
