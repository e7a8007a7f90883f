"""Method ``hinf``: the paper's structure (theta only) by mixed-sensitivity H-infinity synthesis.

The generalised plant is python-control's ``augw(P, W1, W2[, W3])`` for the linear plant P of
eq. (5): exogenous input the tilt reference/disturbance, performance outputs ``W1 S``,
``W2 K S`` (the voltage), ``W3 T``; the controller's input is the tilt error ``e = w - theta``
(input ``"tilt_error"``), its output the voltage.

1. The optimal gamma by ``control.mixsyn`` (SLICOT SB10AD with its gamma iteration).
2. The *central suboptimal* controller at ``gamma_factor`` times that gamma (SB10AD, job 4).
   At the optimum SB10AD's formulas become singular and the controller acquires poles near
   ``-1e10`` (a numerical feed-through); a factor slightly above 1 keeps every pole finite and
   the realisation well conditioned.
3. Reduction of the full controller by each method of ``reductions``
   (:func:`sbtwb_sim.reduction.reduce`) to ``reduced_order``, the unstable part kept exactly.

Weights: ``W1`` bounds the sensitivity (|S| < gamma / |W1|: robustness to plant changes,
disturbance rejection), ``W2`` the controller effort ``|K S|`` [V per rad of output disturbance].
With ``W2 = theta_range / U_max`` the synthesis asks |U| to stay inside the supply for tilt
disturbances up to theta_range; a gamma above 1 says that cannot be had together with ``W1``.
The plant's zero at s = 0 forces ``S(0) = 1`` (a reaction wheel cannot reject a constant torque),
so ``|W1(0)|`` must stay below gamma: W1 is a flat or band-limited weight, not an integrator.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control
import numpy as np
import slycot

from ..analysis import initial_tilt_response
from ..errors import InputError, ReductionError
from ..plant import BikeParameters, linear_plant
from ..reduction import reduce
from .spec import HinfWeights, Weight

__all__ = ["HinfResult", "hinf_design", "peak_voltage_per_deg", "weight_system"]


def weight_system(weight: Weight) -> control.StateSpace:
    """``W(s) = num / den`` (order <= 2) as a ``control.StateSpace``."""
    return control.ss(control.tf(list(weight.num), list(weight.den)))


def _labelled(sys: control.StateSpace, name: str) -> control.StateSpace:
    return control.ss(
        sys.A, sys.B, sys.C, sys.D, inputs=["tilt_error"], outputs=["voltage"], name=name
    )


def peak_voltage_per_deg(params: BikeParameters, controller: control.StateSpace) -> float:
    """The linear loop's peak |U| [V] per degree of initial tilt (controller at rest, 10 s).

    The linear response scales with the tilt, so ``U_max / peak_voltage_per_deg`` is the largest
    start whose linear response stays inside the supply.
    """
    siso = control.ss(controller.A, controller.B, controller.C, controller.D)
    r = initial_tilt_response(linear_plant(params), siso, math.radians(1.0), 10.0)
    return float(r.peak_abs_voltage_v)


@dataclass
class HinfResult:
    """The synthesis and its reductions.

    Attributes
    ----------
    controller : control.StateSpace
        The full (central suboptimal) controller, input ``"tilt_error"``, output ``"voltage"``.
    gamma_optimal, gamma : float
        The optimal gamma and the one the controller is synthesised at.
    reduced : dict
        Method -> reduced controller (order ``reduced_order``).
    reduction_errors : dict
        Method -> why a reduction could not be done (a ReductionError's one line).
    rcond : list of float
        SB10AD's reciprocal condition numbers of the suboptimal synthesis.
    """

    controller: control.StateSpace
    gamma_optimal: float
    gamma: float
    reduced: dict[str, control.StateSpace] = field(default_factory=dict)
    reduction_errors: dict[str, str] = field(default_factory=dict)
    rcond: list[float] = field(default_factory=list)


def hinf_design(params: BikeParameters, weights: HinfWeights, name: str) -> HinfResult:
    """Mixed-sensitivity synthesis and reduction (module docstring)."""
    G = linear_plant(params)
    W1 = weight_system(weights.sensitivity)
    W2 = weight_system(weights.effort)
    W3 = weight_system(weights.complementary) if weights.complementary is not None else None
    extra = () if W3 is None else (W3,)
    try:
        with warnings.catch_warnings():  # augw uses python-control's deprecated connect()
            warnings.simplefilter("ignore", FutureWarning)
            P = control.augw(G, W1, W2, *extra)
            _, _, info = control.mixsyn(G, W1, W2, *extra)
    except (ValueError, ArithmeticError, slycot.exceptions.SlycotError) as exc:
        raise InputError(f"H-infinity synthesis failed ({exc})", key="hinf", value=None) from None
    gamma_opt = float(info[0])
    gamma = weights.gamma_factor * gamma_opt
    try:
        out = slycot.sb10ad(
            P.nstates,
            P.ninputs,
            P.noutputs,
            1,
            1,
            gamma,
            np.asarray(P.A),
            np.asarray(P.B),
            np.asarray(P.C),
            np.asarray(P.D),
            job=4,
        )
    except (ValueError, ArithmeticError, slycot.exceptions.SlycotError) as exc:
        raise InputError(
            f"no suboptimal controller at gamma = {gamma:.4g} ({exc})",
            key="hinf.gamma_factor",
            value=weights.gamma_factor,
        ) from None
    K = _labelled(control.ss(out[1], out[2], out[3], out[4]), name)
    result = HinfResult(K, gamma_opt, float(out[0]) if out[0] else gamma, rcond=list(out[9]))
    result.gamma = gamma
    for method in weights.reductions:
        try:
            Kr = reduce(control.ss(K.A, K.B, K.C, K.D), weights.reduced_order, method=method)
        except ReductionError as exc:
            result.reduction_errors[method] = exc.one_line()
            continue
        result.reduced[method] = _labelled(control.ss(Kr), f"{name}_{method}")
    return result
