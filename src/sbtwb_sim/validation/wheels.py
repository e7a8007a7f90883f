"""The wheels model against the hinge model on the same experiment: NRMS of theta.

The paper's 1 deg test (``scenarios/initial_tilt_15v.toml``: 15 V supply, the loop's default
anti-windup, ideal sensor) is run twice per controller, once on the hinge model and once on the
bicycle on its wheels; the difference of the two tilt histories is measured by the project's NRMS
(:func:`sbtwb_sim.validation.linear.normalized_rms_error`, the hinge run as the reference,
normalised by its peak |theta|). The target is NRMS <= 2 % (:data:`WHEELS_NRMS_TARGET`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import control
import numpy as np

from .. import loop
from ..plant import BikeParameters
from ..sim.config import SimConfig
from ..sim.scenario import load_scenario
from .linear import normalized_rms_error

__all__ = ["WHEELS_NRMS_TARGET", "WheelsHingeComparison", "compare_wheels_hinge", "wheels_config"]

WHEELS_NRMS_TARGET = 0.02
"""The target for the wheels model against the hinge model on the 1 deg test."""


@dataclass(frozen=True)
class WheelsHingeComparison:
    """One controller on both models.

    Attributes
    ----------
    controller : str
        Its name.
    nrms : float
        NRMS of theta, wheels against hinge [-], over the samples both runs have.
    hinge_outcome, wheels_outcome : str
        The loop's outcomes.
    hinge_settling_s, wheels_settling_s : float or None
        Settling times [s].
    hinge_peak_voltage_v, wheels_peak_voltage_v : float
        Largest applied |U| [V].
    """

    controller: str
    nrms: float
    hinge_outcome: str
    wheels_outcome: str
    hinge_settling_s: float | None
    wheels_settling_s: float | None
    hinge_peak_voltage_v: float
    wheels_peak_voltage_v: float

    @property
    def passes(self) -> bool:
        """NRMS within :data:`WHEELS_NRMS_TARGET`."""
        return self.nrms <= WHEELS_NRMS_TARGET


def wheels_config() -> SimConfig:
    """The comparison's experiment: ``scenarios/initial_tilt_15v.toml`` (on the hinge model)."""
    config = load_scenario("initial_tilt_15v").config
    return replace(config, loop=replace(config.loop, model="hinge"))


def compare_wheels_hinge(
    name: str,
    system: control.StateSpace,
    *,
    config: SimConfig | None = None,
    params: BikeParameters | None = None,
) -> WheelsHingeComparison:
    """Run one controller on the hinge and on the wheels model; NRMS of theta between them.

    Parameters
    ----------
    name : str
        The controller's name.
    system : control.StateSpace
        The controller (as :func:`sbtwb_sim.controllers.load` returns it).
    config : SimConfig, optional
        The experiment (its ``model`` and ``wheels`` are set for each run; the wheels keep
        ``config.wheels``); default :func:`wheels_config`.
    params : BikeParameters, optional
        The bicycle (Table I by default).
    """
    cfg = config or wheels_config()
    hinge = loop.simulate(
        replace(cfg, loop=replace(cfg.loop, model="hinge"), wheels=type(cfg.wheels)()),
        system,
        name=name,
        params=params,
    )
    wheels_cfg = replace(cfg, loop=replace(cfg.loop, model="wheels"))
    wheels = loop.simulate(wheels_cfg, system, name=name, params=params)
    n = min(hinge.tilt_rad.size, wheels.tilt_rad.size)
    nrms = normalized_rms_error(
        np.asarray(wheels.tilt_rad[:n], dtype=float), np.asarray(hinge.tilt_rad[:n], dtype=float)
    )
    return WheelsHingeComparison(
        controller=name,
        nrms=nrms,
        hinge_outcome=hinge.outcome,
        wheels_outcome=wheels.outcome,
        hinge_settling_s=hinge.settling_time_s,
        wheels_settling_s=wheels.settling_time_s,
        hinge_peak_voltage_v=hinge.max_abs_voltage_v,
        wheels_peak_voltage_v=wheels.max_abs_voltage_v,
    )
