"""``sbtwb learn``: a linear balance policy learned on ``sbtwb/Balance-v0`` by Augmented Random
Search (:mod:`sbtwb_sim.learn.ars`), written as a controller file (``docs/envs.md``)."""

from __future__ import annotations

from .ars import ArsResult, learn, policy_controller
from .output import learning_curve, write_controller
from .spec import LearnSpec, load_spec

__all__ = [
    "ArsResult",
    "LearnSpec",
    "learn",
    "learning_curve",
    "load_spec",
    "policy_controller",
    "write_controller",
]
