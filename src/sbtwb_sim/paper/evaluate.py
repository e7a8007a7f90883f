"""One controller on the bicycle: its description, closed-loop verdict, margins and response."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis import Margins, Response, Verdict, initial_tilt_response, margins, verdict
from ..analysis.describe import SystemDescription, describe
from ..errors import InputError

__all__ = ["THETA0_RAD", "Evaluation", "evaluate", "tilt_deviation"]

THETA0_RAD = math.pi / 180
"""The paper's initial tilt: 1 degree."""


@dataclass
class Evaluation:
    """A controller and what the analysis says about it.

    Attributes
    ----------
    key : str
        ``"printed:NAME"`` or ``"METHOD:ORDER"``.
    label : str
        A short human name (``"DPP 4 (printed)"``).
    kind : str
        ``"printed"`` (a controller file, verbatim) or ``"computed"`` (this project's reduction).
    method, order : str, int
        Reduction method (``"full"`` for eq. 7) and order.
    system : control.StateSpace or None
        None when the controller could not be produced (see ``error``).
    error : str or None
        Why it could not be produced (e.g. the order would split a complex pair).
    description, verdict, margins, response
        The analysis; None when ``system`` is None.
    reduction : dict or None
        For computed controllers: the indices the method ranked by, the unstable part kept.
    """

    key: str
    label: str
    kind: str
    method: str
    order: int
    system: control.StateSpace | None = field(repr=False, default=None)
    error: str | None = None
    description: SystemDescription | None = field(repr=False, default=None)
    verdict: Verdict | None = field(repr=False, default=None)
    margins: Margins | None = field(repr=False, default=None)
    response: Response | None = field(repr=False, default=None)
    reduction: dict[str, Any] | None = field(repr=False, default=None)
    source: str = ""

    @property
    def available(self) -> bool:
        """Whether the controller exists (was loaded or computed)."""
        return self.system is not None

    def to_dict(self) -> dict[str, Any]:
        """Everything but the sampled response, JSON-friendly."""
        out: dict[str, Any] = {
            "key": self.key,
            "label": self.label,
            "kind": self.kind,
            "method": self.method,
            "order": self.order,
            "source": self.source,
            "available": self.available,
            "error": self.error,
        }
        if self.available:
            assert self.description and self.verdict and self.margins and self.response
            out["controller"] = self.description.to_dict()
            out["verdict"] = self.verdict.to_dict()
            out["margins"] = self.margins.to_dict()
            out["response"] = self.response.metrics()
        if self.reduction is not None:
            out["reduction"] = self.reduction
        return out


def evaluate(
    plant: control.StateSpace,
    system: control.StateSpace | None,
    *,
    key: str,
    label: str,
    kind: str,
    method: str,
    order: int,
    error: str | None = None,
    reduction: dict[str, Any] | None = None,
    source: str = "",
    theta0_rad: float = THETA0_RAD,
    duration_s: float = 5.0,
    dt_s: float = 1e-3,
) -> Evaluation:
    """Analyse one controller on the plant (or record why it does not exist)."""
    ev = Evaluation(
        key=key,
        label=label,
        kind=kind,
        method=method,
        order=order,
        error=error,
        reduction=reduction,
        source=source,
    )
    if system is None:
        return ev
    ev.system = system
    ev.description = describe(system)
    ev.verdict = verdict(plant, system)
    ev.margins = margins(plant, system)
    ev.response = initial_tilt_response(
        plant, system, theta0_rad=theta0_rad, duration_s=duration_s, dt_s=dt_s
    )
    return ev


def tilt_deviation(a: Evaluation, b: Evaluation) -> float:
    """``max_t |theta_a(t) - theta_b(t)| / |theta0|`` of two responses on the same time grid."""
    if a.response is None or b.response is None:
        raise InputError("both controllers must exist", key="controller", value=(a.key, b.key))
    if a.response.time_s.shape != b.response.time_s.shape:
        raise InputError("responses on different time grids", key="controller")
    with np.errstate(over="ignore", invalid="ignore"):
        diff = np.abs(a.response.tilt_rad - b.response.tilt_rad)
    value = float(np.max(diff)) if np.all(np.isfinite(diff)) else math.inf
    return value / abs(a.response.theta0_rad)
