"""Moved to :mod:`sbtwb_sim.sensors` (the sensor models); kept for existing imports."""

from ..sensors import *  # noqa: F403
from ..sensors import __all__  # noqa: F401
