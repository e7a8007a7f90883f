"""The nonlinear simulation: MuJoCo model, discretised controllers, sensors, fixed-rate loop."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import control

    from ..plant import BikeParameters
    from .config import SimConfig
    from .result import RunResult

__all__ = ["simulate_batch"]


def simulate_batch(
    configs: Sequence[SimConfig],
    controller: control.StateSpace,
    *,
    name: str,
    params: Sequence[BikeParameters] | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[RunResult]:
    """Run one controller on many experiments (interface 3 of the coordination notes).

    TEMPORARY SHIM of the campaign branch: it calls :func:`sbtwb_sim.sim.loop.simulate` once
    per configuration. The loop branch's batched kernel (its "milestone 2") replaces this
    function with the real one; the signature is the same.

    Parameters
    ----------
    configs : sequence of SimConfig
        One experiment per bicycle.
    controller : control.StateSpace
        The continuous-time controller (the same for every bicycle).
    name : str
        The controller's name, for the results.
    params : sequence of BikeParameters, optional
        One bicycle per configuration (Table I for all by default).
    progress : callable, optional
        Called with the fraction of the batch done (0..1).
    """
    from .loop import simulate

    if params is not None and len(params) != len(configs):
        raise ValueError(f"{len(params)} parameter sets for {len(configs)} configurations")
    out = []
    for i, config in enumerate(configs):
        out.append(
            simulate(config, controller, name=name, params=None if params is None else params[i])
        )
        if progress is not None:
            progress((i + 1) / len(configs))
    return out
