"""Moved to :mod:`sbtwb_sim.task.outcome` (the outcome rules); kept for existing imports."""

from ..task.outcome import *  # noqa: F403
from ..task.outcome import __all__  # noqa: F401
