"""Method ``lqg``: state feedback on ``(theta, theta_dot, phi_dot)``, weights found by a search.

Synthesis (one candidate)
-------------------------
LQR on the linear plant of eq. (5) with ``J = int x^T Q x + R U^2 dt``::

    Q = q_z w w^T + diag(q_theta, q_theta_dot, q_w),   R = control_weight

where ``w`` is the left eigenvector of the unstable mode (``w_theta = 1``,
:func:`sbtwb_sim.design.bounds.unstable_mode`) and ``z = w^T x`` its coordinate. A large ``q_z``
makes the feedback use the full voltage towards recovery as soon as ``z`` is off zero: the
saturated loop then approaches the largest recoverable start, the linear bound
``|w^T B| U_max / lambda`` (5.785 deg at 15 V). ``q_w`` brakes the flywheel after a recovery: the
flywheel's slow mode (about -0.2 rad/s open loop) otherwise holds the frame leaning against the
back-EMF torque for many seconds, outside the 0.1 deg band that ``balanced`` asks for. The gain
is ``K = R^-1 B^T P`` (python-control ``lqr``, SLICOT SB02MD), ``U = -K x``.

The controller from the measurements: when the spec's ``sensors.inputs`` are all three states
(``tilt``, ``tilt_rate``, ``wheel_speed``) it is the static gain ``D = -K`` (no state, nothing to
wind up). When a state is not measured, a steady-state Kalman filter (python-control ``lqe``)
estimates it from the measured ones: process noise on the input (``process_noise_v`` [V]),
measurement noise ``measurement_noise`` per signal; the controller is
``xhat' = (A - B K - L C_m) xhat + L y``, ``U = -K xhat``. The loop feeds the applied voltage to
the estimator through its anti-windup correction (:mod:`sbtwb_sim.discrete`).

Search (bounded)
----------------
The grid ``mode_weight x wheel_speed_weight`` is tried in order (``q_z`` outer), at most
``max_candidates`` points and at most ``max_seconds`` of wall time (the best so far is kept and the
result says the search was cut). Each candidate is first checked for linear closed-loop
stability at nominal and at every robustness case (:func:`~sbtwb_sim.design.evaluate.robust_cases`);
an unstable one scores 0 without a simulation. The others are scored in MuJoCo by the project's
capture-angle search (``resolution_deg``, no monotonicity checks) at each target the spec sets
(ideal sensors; the IMU and encoder models; the current limit):
``score = min_i capture_i / target_i``. The highest score wins. Several candidates at the
capture bound score the same; such a tie is decided by what the capture cannot see, in order:

1. the robust margin: the smallest damping ratio of the linear loop over the corners of the
   spec's uncertainty set (:func:`~sbtwb_sim.design.robust.corner_damping`). A candidate that
   reaches ``WELL_DAMPED`` (``1/sqrt(2)``: no resonance peak of a second-order pair, the classical
   well-damped bound) at every corner beats one that does not; between two below it the larger
   damping ratio wins;
2. between two well-damped candidates, further damping buys no more in the time response, and
   the one that holds the balance on the real sensors for less power wins: the mean power of one
   run from upright with the IMU and encoder models (:func:`~sbtwb_sim.design.evaluate.hold_power`;
   a run that does not end ``balanced`` counts as infinite power). The gains that reach the
   capture bound sooner amplify the sensors' noise and the encoder's quantisation more;
3. then the earlier candidate.
Deterministic: the loop, the sensors' noise (seed 0) and the grid are; only a cut by
``max_seconds`` depends on the machine.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import control
import numpy as np

from ..plant import BikeParameters, plant_matrices
from .bounds import unstable_mode
from .evaluate import (
    capture,
    hold_power,
    is_stable,
    measurement_matrix,
    robust_cases,
    target_list,
)
from .robust import corner_damping, uncertainty_set
from .spec import DesignSpec, LqgWeights

__all__ = [
    "WELL_DAMPED",
    "Candidate",
    "LqgResult",
    "candidates",
    "lqg_controller",
    "lqr_gain",
    "prefer",
    "search",
]

WELL_DAMPED = 1.0 / np.sqrt(2.0)
"""The damping ratio [-] from which a second-order pair has no resonance peak."""

_STATES = ("tilt", "tilt_rate", "wheel_speed")


def lqr_gain(params: BikeParameters, weights: LqgWeights, q_z: float, q_w: float) -> np.ndarray:
    """The LQR gain ``K`` (1 x 3, [V/rad, V s/rad, V s/rad]) for the weights of one candidate."""
    A, B, _, _ = plant_matrices(params)
    _, w = unstable_mode(params)
    Q = q_z * np.outer(w, w) + np.diag([weights.tilt_weight, weights.tilt_rate_weight, q_w])
    K, _, _ = control.lqr(A, B, Q, np.array([[weights.control_weight]]))
    return np.asarray(K, dtype=float).reshape(1, 3)


def lqg_controller(
    params: BikeParameters, K: np.ndarray, inputs: tuple[str, ...], weights: LqgWeights
) -> control.StateSpace:
    """The controller ``U = -K x`` from the measured ``inputs`` (module docstring).

    Returns
    -------
    control.StateSpace
        Inputs labelled ``inputs``, output ``"voltage"``; static when every state is measured.
    """
    K = np.asarray(K, dtype=float).reshape(1, 3)
    Cm = measurement_matrix(inputs)
    if set(inputs) == set(_STATES):
        D = -K @ np.linalg.inv(Cm)  # Cm is a permutation
        return control.ss(
            np.zeros((0, 0)),
            np.zeros((0, 3)),
            np.zeros((1, 0)),
            D,
            inputs=list(inputs),
            outputs=["voltage"],
            name="lqg",
        )
    A, B, _, _ = plant_matrices(params)
    noise = np.array([weights.measurement_noise[s] for s in inputs]) ** 2
    L, _, _ = control.lqe(A, B, Cm, np.array([[weights.process_noise_v**2]]), np.diag(noise))
    L = np.asarray(L, dtype=float)
    Ac = A - B @ K - L @ Cm
    return control.ss(
        Ac,
        L,
        -K,
        np.zeros((1, len(inputs))),
        inputs=list(inputs),
        outputs=["voltage"],
        states=["theta_hat", "theta_dot_hat", "phi_dot_hat"],
        name="lqg",
    )


@dataclass
class Candidate:
    """One point of the search and what it scored.

    Attributes
    ----------
    mode_weight, wheel_speed_weight : float
        q_z and q_w.
    gain : list of float
        K over ``[theta, theta_dot, phi_dot]``.
    closed_loop_poles : list of complex
        Of the linear state-feedback loop ``A - B K`` [1/s].
    linear_robust : bool
        Stable at nominal and at every robustness case (linear).
    captures_deg : dict
        Capture angle per target key (``capture_deg``, ``capture_imu_deg``,
        ``capture_current_limit_deg``).
    score : float
        ``min_i capture_i / target_i`` (0 when not linear_robust).
    min_damping_ratio : float or None
        The robust margin's damping ratio [-], computed for a candidate that ties the best.
    hold_power_w : float or None
        Mean power [W] of the upright run on the IMU and encoder models (infinite when it does
        not end balanced), computed for a well-damped candidate that ties a well-damped best.
    """

    mode_weight: float
    wheel_speed_weight: float
    gain: list[float]
    closed_loop_poles: list[complex]
    linear_robust: bool
    captures_deg: dict[str, float] = field(default_factory=dict)
    score: float = 0.0
    min_damping_ratio: float | None = None
    hold_power_w: float | None = None


@dataclass
class LqgResult:
    """The search's outcome.

    Attributes
    ----------
    controller : control.StateSpace
        The winner's controller.
    best : Candidate
    candidates : list of Candidate
        Every candidate tried, in order.
    cut_by_time : bool
        The search stopped at ``max_seconds`` before trying every candidate.
    wall_s : float
        Wall time of the search [s].
    """

    controller: control.StateSpace
    best: Candidate
    candidates: list[Candidate]
    cut_by_time: bool
    wall_s: float


def candidates(weights: LqgWeights) -> list[tuple[float, float]]:
    """The grid points ``(q_z, q_w)`` the search tries, in order, at most ``max_candidates``."""
    grid = [(qz, qw) for qz in weights.mode_weight for qw in weights.wheel_speed_weight]
    return grid[: weights.max_candidates]


def search(spec: DesignSpec, progress: Callable[[str], None] | None = None) -> LqgResult:
    """Find the LQR weights on the spec's grid that best meet its targets (module docstring)."""
    weights = spec.lqg
    assert weights is not None
    start = time.perf_counter()
    cases = robust_cases(spec)
    tried: list[Candidate] = []
    best: Candidate | None = None
    best_ctrl = None
    cut = False
    grid = candidates(weights)
    A, B, _, _ = plant_matrices(spec.params)
    for i, (qz, qw) in enumerate(grid):
        if time.perf_counter() - start > weights.max_seconds and tried:
            cut = True
            break
        K = lqr_gain(spec.params, weights, qz, qw)
        ctrl = lqg_controller(spec.params, K, spec.inputs, weights)
        ok = is_stable(spec.params, ctrl) and all(is_stable(c.linear_params, ctrl) for c in cases)
        cand = Candidate(
            mode_weight=qz,
            wheel_speed_weight=qw,
            gain=K.ravel().tolist(),
            closed_loop_poles=np.linalg.eigvals(A - B @ K).tolist(),
            linear_robust=ok,
        )
        if ok:
            ratios = []
            for key, target, sensor, limited in target_list(spec):
                angle = capture(
                    ctrl,
                    spec,
                    name=spec.name,
                    sensor=sensor,
                    current_limited=limited,
                    resolution_deg=weights.resolution_deg,
                )
                cand.captures_deg[key] = angle
                ratios.append(angle / target)
            cand.score = min(ratios)
        tried.append(cand)
        if progress is not None:
            caps = ", ".join(f"{k} {v:.3f}" for k, v in cand.captures_deg.items()) or "unstable"
            progress(
                f"candidate {i + 1}/{len(grid)}: q_z = {qz:g}, q_w = {qw:g}: {caps}; "
                f"score {cand.score:.3f}"
            )
        previous = best
        if best is None or _better(cand, ctrl, best, best_ctrl, spec):
            best, best_ctrl = cand, ctrl
        if progress is not None and previous is not None and cand.min_damping_ratio is not None:
            progress(_tie_line(cand, previous, best is cand))
    assert best is not None and best_ctrl is not None
    return LqgResult(best_ctrl, best, tried, cut, time.perf_counter() - start)


def _tie_line(cand: Candidate, previous: Candidate, won: bool) -> str:
    """One progress line on a tie: the figures that decided it and which candidate won."""

    def figures(c: Candidate) -> str:
        hold = "" if c.hold_power_w is None else f", hold power {c.hold_power_w:.3g} W"
        return (
            f"q_z = {c.mode_weight:g}, q_w = {c.wheel_speed_weight:g} "
            f"(damping ratio {c.min_damping_ratio:.3f}{hold})"
        )

    winner = cand if won else previous
    return (
        f"  tie: {figures(cand)} against {figures(previous)}: "
        f"q_z = {winner.mode_weight:g}, q_w = {winner.wheel_speed_weight:g} is kept"
    )


def _damping(cand: Candidate, ctrl: control.StateSpace, spec: DesignSpec) -> float:
    """The candidate's robust damping ratio (computed once, kept on the candidate)."""
    if cand.min_damping_ratio is None:
        cand.min_damping_ratio = corner_damping(spec.params, ctrl, uncertainty_set(spec))[2][0]
    return cand.min_damping_ratio


def _hold(cand: Candidate, ctrl: control.StateSpace, spec: DesignSpec) -> float:
    """The candidate's hold power [W] (computed once, kept on the candidate)."""
    if cand.hold_power_w is None:
        outcome, power = hold_power(ctrl, spec, name=spec.name)
        cand.hold_power_w = power if outcome == "balanced" else float("inf")
    return cand.hold_power_w


def prefer(damping: tuple[float, float], hold: Callable[[], tuple[float, float]]) -> bool:
    """The tie-break (module docstring): does the challenger beat the best so far?

    Parameters
    ----------
    damping : tuple of float
        Robust damping ratios [-] of the challenger and of the best so far.
    hold : callable
        Returns their hold powers [W]; called only when both are well damped.
    """
    well = (damping[0] >= WELL_DAMPED, damping[1] >= WELL_DAMPED)
    if well != (True, True):
        return well[0] > well[1] or (well == (False, False) and damping[0] > damping[1])
    power = hold()
    return power[0] < power[1]


def _better(
    cand: Candidate,
    ctrl: control.StateSpace,
    best: Candidate,
    best_ctrl: control.StateSpace | None,
    spec: DesignSpec,
) -> bool:
    """The higher score; at a tie (above 0) :func:`prefer` (module docstring)."""
    if cand.score != best.score or cand.score == 0.0 or best_ctrl is None:
        return cand.score > best.score
    damping = (_damping(cand, ctrl, spec), _damping(best, best_ctrl, spec))
    return prefer(damping, lambda: (_hold(cand, ctrl, spec), _hold(best, best_ctrl, spec)))
