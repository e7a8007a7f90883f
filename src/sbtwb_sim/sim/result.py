"""Moved to :mod:`sbtwb_sim.task.result` (the run record); kept for existing imports."""

from ..task.result import *  # noqa: F403
from ..task.result import __all__  # noqa: F401
