"""The nonlinear simulation: MuJoCo model, discretised controllers, sensors, fixed-rate loop.

``simulate`` and ``simulate_batch`` (:mod:`sbtwb_sim.loop`) are importable from here; they are
loaded on first use, so importing a light submodule (``config``, ``scenario``) does not load
MuJoCo.
"""

from __future__ import annotations

from typing import Any

__all__ = ["simulate", "simulate_batch"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from .. import loop

        return getattr(loop, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
