"""Moved to :mod:`sbtwb_sim.discrete` (the discretisation); kept for existing imports."""

from ..discrete import *  # noqa: F403
from ..discrete import __all__  # noqa: F401
