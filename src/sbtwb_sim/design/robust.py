"""The robust margin of a controller over an uncertainty set of the linear plant (eq. 5).

An *uncertainty set* is a box: an interval ``[lo, hi]`` for each uncertain parameter of
:class:`~sbtwb_sim.plant.BikeParameters` (absolute values, SI units) and for a payload, a point
mass ``payload_kg`` rigidly on the frame at ``payload_height_m`` above the contact line
(combined with the frame by :func:`~sbtwb_sim.design.evaluate.payload_parameters`). It comes from
a design spec's ``[uncertainty]`` table, from an identified parameter file's ``[intervals]``
(:mod:`.uncertainty`), or,
without either, from the spec's ``[robustness]`` (the 8 corners of its relative spreads of m1,
h1 and I1 and a payload interval from 0 to ``payload_kg`` at ``payload_height_m``).

The *robust margin* (:func:`robust_margin`):

- every corner of the box (each interval at either end; a degenerate interval counts once), the
  linear closed loop's eigenvalues (:func:`~sbtwb_sim.design.evaluate.closed_loop_poles`) and
  their smallest damping ratio ``zeta = -Re(lambda) / |lambda|`` (poles inside the project's
  axis band, :func:`sbtwb_sim.poles.classify`'s ``marginal``, are left out: a structural pole at
  the origin has no damping ratio); the margin is the smallest over the corners, negative when a
  corner is unstable. The corners bound the set only where the damping is monotone in each
  parameter; a corner search is what the review's check and the paper's robustness argument use.
- the *largest payload kept*: at each end of the payload height interval, the mass ``m`` such
  that the loop is stable (:func:`~sbtwb_sim.design.evaluate.is_stable`) for every payload in
  ``[0, m]``, on the nominal bicycle and on every corner of the bicycle's intervals (robust); a
  scan of ``PAYLOAD_SCAN`` steps up to ``payload_search_max_kg``, then bisection to
  ``PAYLOAD_RESOLUTION_KG`` in the first step that fails. A set that stays stable to the top of
  the search reports the top (``payload_capped``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from typing import Any

import control
import numpy as np

from ..plant import BikeParameters
from ..poles import MARGINAL, classify
from .evaluate import closed_loop_poles, is_stable, payload_parameters
from .spec import DesignSpec, Robustness
from .uncertainty import UncertaintySet

__all__ = [
    "PAYLOAD_RESOLUTION_KG",
    "PAYLOAD_SCAN",
    "RobustMargin",
    "corner_damping",
    "damping_ratio",
    "from_robustness",
    "robust_margin",
    "uncertainty_set",
]

PAYLOAD_SCAN = 50
"""Steps of the payload scan before the bisection."""

PAYLOAD_RESOLUTION_KG = 0.01
"""The bisection of the largest payload stops at this width [kg]."""


@dataclass(frozen=True)
class RobustMargin:
    """What :func:`robust_margin` finds.

    Attributes
    ----------
    corners, stable_corners : int
        The number of corners, and of those whose linear loop is stable.
    min_damping_ratio : float
        The smallest damping ratio over every corner's poles [-] (negative: a corner unstable).
    worst_corner : str
        The corner where it is found.
    worst_poles : list of complex
        That corner's least damped pole (and its conjugate) [1/s].
    largest_payload_kg : float
        The largest payload kept on the nominal bicycle, over the payload heights [kg].
    largest_payload_robust_kg : float
        The same at every corner of the bicycle's intervals [kg].
    payload_capped : bool
        The search reached its top still stable (the payload kept is at least that).
    """

    corners: int
    stable_corners: int
    min_damping_ratio: float
    worst_corner: str
    worst_poles: list[complex]
    largest_payload_kg: float
    largest_payload_robust_kg: float
    payload_capped: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly (poles as ``[re, im]``)."""
        return {
            "corners": self.corners,
            "stable_corners": self.stable_corners,
            "min_damping_ratio": self.min_damping_ratio,
            "worst_corner": self.worst_corner,
            "worst_poles": [[p.real, p.imag] for p in self.worst_poles],
            "largest_payload_kg": self.largest_payload_kg,
            "largest_payload_robust_kg": self.largest_payload_robust_kg,
            "payload_capped": self.payload_capped,
        }


def from_robustness(params: BikeParameters, robustness: Robustness) -> UncertaintySet:
    """The set of a spec's ``[robustness]``: its corners and a payload from 0 to its mass."""
    r = robustness
    intervals = {
        key: (getattr(params, key) * (1 - spread), getattr(params, key) * (1 + spread))
        for key, spread in (("m1", r.m1), ("h1", r.h1), ("I1", r.I1))
    }
    height = (r.payload_height_m, r.payload_height_m)
    return UncertaintySet(intervals, (0.0, r.payload_kg), height)


def damping_ratio(poles: np.ndarray) -> tuple[float, list[complex]]:
    """The smallest damping ratio of ``poles`` outside the axis band, and its pole pair."""
    ev = np.asarray(poles, dtype=complex)
    labels, _ = classify(ev)
    kept = ev[labels != MARGINAL]
    if kept.size == 0:
        return math.inf, []
    zeta = -kept.real / np.abs(kept)
    k = int(np.argmin(zeta))
    worst = kept[k]
    pair = [complex(worst)] if worst.imag == 0 else [complex(worst), complex(np.conj(worst))]
    return float(zeta[k]), pair


def _bike_corners(params: BikeParameters, unc: UncertaintySet) -> list[tuple[str, BikeParameters]]:
    """Every corner of the parameter intervals (nominal when there are none)."""
    names = sorted(unc.intervals)
    ends = [sorted(set(unc.intervals[n])) for n in names]
    out = []
    for combo in itertools.product(*ends):
        values = dict(zip(names, combo, strict=True))
        label = ", ".join(f"{n} {v:.6g}" for n, v in values.items()) or "nominal"
        out.append((label, replace(params, **values)))
    return out


def _corners(params: BikeParameters, unc: UncertaintySet) -> list[tuple[str, BikeParameters]]:
    """Every corner of the box, the payload combined with the frame."""
    out = []
    for label, bike in _bike_corners(params, unc):
        for mass in sorted(set(unc.payload_kg)):
            for height in sorted(set(unc.payload_height_m)):
                if mass == 0.0:
                    if height == min(unc.payload_height_m):  # no payload: height irrelevant
                        out.append((f"{label}, no payload", bike))
                    continue
                loaded = payload_parameters(bike, mass, height)
                out.append((f"{label}, payload {mass:g} kg at {height:g} m", loaded))
    return out


def _first_loss(stable: Any, top: float) -> float:
    """The largest m with ``stable(x)`` for every scanned x in [0, m] (module docstring)."""
    step = top / PAYLOAD_SCAN
    lo = 0.0
    for k in range(1, PAYLOAD_SCAN + 1):
        if not stable(k * step):
            hi = k * step
            while hi - lo > PAYLOAD_RESOLUTION_KG:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if stable(mid) else (lo, mid)
            return lo
        lo = k * step
    return top


def _largest_payload(
    bikes: list[BikeParameters], controller: control.StateSpace, unc: UncertaintySet
) -> float:
    """The largest payload kept on every one of ``bikes`` at every payload height end [kg]."""

    def stable(mass: float) -> bool:
        return all(
            is_stable(payload_parameters(b, mass, h), controller)
            for b in bikes
            for h in sorted(set(unc.payload_height_m))
        )

    if not all(is_stable(b, controller) for b in bikes):
        return 0.0
    return _first_loss(stable, unc.payload_search_max_kg)


def corner_damping(
    params: BikeParameters, controller: control.StateSpace, unc: UncertaintySet
) -> tuple[int, int, tuple[float, str, list[complex]]]:
    """The corners' part of the margin: their number, how many are stable, and the worst one's
    ``(damping ratio, label, pole pair)``."""
    worst: tuple[float, str, list[complex]] = (math.inf, "", [])
    stable = 0
    corners = _corners(params, unc)
    for label, bike in corners:
        zeta, pair = damping_ratio(closed_loop_poles(bike, controller))
        stable += is_stable(bike, controller)
        if zeta < worst[0]:
            worst = (zeta, label, pair)
    return len(corners), int(stable), worst


def uncertainty_set(spec: DesignSpec) -> UncertaintySet:
    """The spec's ``[uncertainty]``, or the box of its ``[robustness]`` without one."""
    if spec.uncertainty is not None:
        return spec.uncertainty
    return from_robustness(spec.params, spec.robustness)


def robust_margin(
    params: BikeParameters, controller: control.StateSpace, unc: UncertaintySet
) -> RobustMargin:
    """The robust margin of ``controller`` over ``unc`` around ``params`` (module docstring).

    Parameters
    ----------
    params : BikeParameters
        The nominal bicycle (the parameters without an interval keep these values).
    controller : control.StateSpace
        The controller, its inputs named as :func:`~.evaluate.closed_loop_poles` reads them.
    unc : UncertaintySet
        The box.

    Returns
    -------
    RobustMargin
    """
    corners, stable, worst = corner_damping(params, controller, unc)
    bikes = [b for _, b in _bike_corners(params, unc)]
    nominal = _largest_payload([params], controller, unc)
    robust = _largest_payload(bikes, controller, unc)
    return RobustMargin(
        corners=corners,
        stable_corners=stable,
        min_damping_ratio=worst[0],
        worst_corner=worst[1],
        worst_poles=worst[2],
        largest_payload_kg=nominal,
        largest_payload_robust_kg=robust,
        payload_capped=nominal >= unc.payload_search_max_kg,
    )
