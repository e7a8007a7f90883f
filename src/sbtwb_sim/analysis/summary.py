"""One controller on the plant, summarised: description, verdict, margins and tilt response."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import control

from .describe import describe_controller
from .margins import margins
from .response import initial_tilt_response
from .verdict import verdict

__all__ = ["loop_summary"]


def loop_summary(
    plant: control.StateSpace,
    controller: control.StateSpace,
    *,
    theta0_rad: float,
    duration_s: float,
    dt_s: float,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """The closed loop's analysis as JSON-ready parts.

    Parameters
    ----------
    plant, controller : control.StateSpace
        Continuous time: the SISO plant and a controller fed by measured signals
        (:func:`sbtwb_sim.analysis.closed_loop`).
    theta0_rad : float
        Initial tilt of the response [rad], the controller at rest.
    duration_s, dt_s : float
        Response window and sample step [s].
    progress : callable, optional
        Called with the fraction of the response computed.

    Returns
    -------
    dict
        ``{"description", "verdict", "margins", "response"}``: the controller's
        :func:`~.describe.describe_controller`, the :func:`verdict` and :func:`margins` as
        dicts, and the response's metrics (SI units).
    """
    v = verdict(plant, controller)
    m = margins(plant, controller)
    r = initial_tilt_response(
        plant,
        controller,
        theta0_rad=theta0_rad,
        duration_s=duration_s,
        dt_s=dt_s,
        progress=progress,
    )
    return {
        "description": describe_controller(controller),
        "verdict": v.to_dict(),
        "margins": m.to_dict(),
        "response": r.metrics(),
    }
