"""``simulate`` and ``simulate_batch``: the loop's two entry points.

:func:`simulate` is a batch of one; :func:`simulate_batch` groups its configs by what one model
must share (:func:`~sbtwb_sim.loop.plan.group_key`) and runs each group through the kernel
(:mod:`sbtwb_sim.loop.kernel`).

A bicycle's run is bit for bit the same in a batch of any size (so in ``sbtwb run`` and in a
campaign batch of 1,000): the bicycles are independent trees of one model, the controllers'
update sums each row in the same order whatever N is (``numpy.einsum``), and the sensors are
elementwise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import control

from ..discrete import ControllerImplementation
from ..errors import InputError
from ..plant import BikeParameters, bike_or_default
from ..sim.config import SimConfig
from ..task.result import RunResult
from .kernel import run_kernel
from .observer import Progress
from .plan import group_key, plan_group

__all__ = ["simulate", "simulate_batch"]


def simulate(
    config: SimConfig,
    controller: control.StateSpace | None,
    *,
    name: str,
    params: BikeParameters | None = None,
    progress: Callable[[float], None] | None = None,
    implementation: ControllerImplementation | None = None,
) -> RunResult:
    """Run one controller in one experiment: a batch of one through the kernel.

    Parameters
    ----------
    config : SimConfig
        The experiment (initial tilt, loop, supply, anti-windup, sensors, disturbances, outcome
        rules).
    controller : control.StateSpace or None
        Continuous-time controller from its measured signals (``input_labels``, see
        :data:`sbtwb_sim.controllers.SIGNALS`; one unnamed input is the tilt error e [rad]) to
        the voltage U [V], e.g. from :func:`sbtwb_sim.controllers.load`; discretised here at
        ``config.loop.loop_rate_hz`` and run with ``config.loop.anti_windup``. May be None when
        ``implementation`` is given.
    name : str
        The controller's name, for the result.
    params : BikeParameters, optional
        The bicycle (Table I by default), including the driver's ``current_limit_a``.
    progress : callable, optional
        Called with the fraction done (0..1) about a hundred times per run.
    implementation : ControllerImplementation, optional
        Replaces the library's own discretised controller (the protocol of
        :mod:`sbtwb_sim.discrete`); it is reset before the run.

    Returns
    -------
    RunResult
        Every sample from t = 0 to the end (or the fall); see :mod:`sbtwb_sim.task.result`.

    Raises
    ------
    InputError
        A controller the loop cannot run (the key and the value are named).
    SimulationInterrupted
        On KeyboardInterrupt; ``.partial`` holds the run so far.
    """
    if implementation is None and controller is None:
        raise InputError("needs a controller or an implementation", key="controller")
    plan = plan_group([config], [bike_or_default(params)])
    observer = Progress(progress, plan.samples)
    return run_kernel(plan, controller, name, implementation=implementation, progress=observer)[0]


def simulate_batch(
    configs: Sequence[SimConfig],
    controller: control.StateSpace,
    *,
    name: str,
    params: Sequence[BikeParameters] | None = None,
    progress: Callable[[float], None] | None = None,
    poses: bool = True,
) -> list[RunResult]:
    """Run one controller on many bicycles through the batched kernel.

    Parameters
    ----------
    configs : sequence of SimConfig
        One experiment per bicycle (any mix of durations, tilts, supplies, anti-windup schemes,
        delays, sensors, seeds and disturbances).
    controller : control.StateSpace
        The continuous-time controller, as for :func:`simulate` (one for the whole batch).
    name : str
        The controller's name, for every result.
    params : sequence of BikeParameters, optional
        One bicycle per config (Table I for all by default): masses, inertias, heights, motor
        constants, current limits.
    progress : callable, optional
        Called with the fraction of the batch done (0..1).
    poses : bool
        Compute the body poses (``body_pos_m``, ``body_quat_wxyz``, for recordings); False
        leaves them empty (zero bodies), which a campaign does not need.

    Returns
    -------
    list of RunResult
        One per config, in order. Each equals the single run of :func:`simulate` bit for bit:
        the bicycles are independent trees of one model, and every bicycle's arithmetic
        (controller, sensors) is elementwise or summed in the same order for any batch size.

    Notes
    -----
    Configs that differ in the model kind, the loop rate, the physics step, the discretisation
    or gravity cannot share a model: they run as separate groups, one kernel call each. Each
    result's ``wall_s`` is its share of its group's loop time (the group's time / its size). Ctrl-C
    raises :class:`~sbtwb_sim.loop.kernel.SimulationInterrupted` whose ``partials`` hold every
    run of the group in progress.
    """
    configs = list(configs)
    bikes = list(params) if params is not None else [BikeParameters()] * len(configs)
    if len(bikes) != len(configs):
        raise InputError(
            f"needs one BikeParameters per config ({len(configs)})",
            key="params",
            value=len(bikes),
        )
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, (cfg, bike) in enumerate(zip(configs, bikes, strict=True)):
        groups.setdefault(group_key(cfg, bike), []).append(i)
    out: list[RunResult | None] = [None] * len(configs)
    total = max(1, len(configs))
    done = 0
    for members in groups.values():
        plan = plan_group([configs[i] for i in members], [bikes[i] for i in members])

        def report(fraction: float, start: int = done, size: int = len(members)) -> None:
            if progress is not None:
                progress((start + fraction * size) / total)

        observer = Progress(report if progress is not None else None, plan.samples)
        results = run_kernel(plan, controller, name, progress=observer, record_poses=poses)
        for i, result in zip(members, results, strict=True):
            out[i] = result
        done += len(members)
    return [r for r in out if r is not None]
