"""Checking a controller against a design's targets: capture angles and robustness runs.

Everything here runs the project's own loop (:func:`sbtwb_sim.loop.simulate` through
:func:`sbtwb_sim.capture.capture_angle`); nothing simulates on its own. The linear checks use
the closed loop of eq. (5) and the controller in state space.

- :func:`measurement_matrix`: what each controller input measures, as rows over the plant states
  ``[theta, theta_dot, phi_dot]`` (``tilt_error`` = -theta, ``tilt`` = theta, ``tilt_rate`` =
  theta_dot, ``wheel_speed`` = phi_dot).
- :func:`closed_loop_poles`: eigenvalues of the linear closed loop for any controller inputs.
- :func:`robust_cases`: the 8 corners of the parameter box and the payload run of a spec.
- :func:`capture`: the capture angle at the spec's supply under one sensor / current limit.
- :func:`target_list`, :func:`check_targets`: the spec's capture targets, and one run from each
  target angle (a controller meets a target when it balances from it).
- :func:`robust_runs`: every robustness run from ``robustness.tilt_deg`` in MuJoCo.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, replace

import control
import numpy as np

from .. import loop
from ..analysis import verdict
from ..analysis.feedback import controller_inputs
from ..capture import capture_angle, capture_config
from ..errors import InputError
from ..plant import BikeParameters, linear_plant, plant_matrices
from ..poles import STABLE, classify
from ..sim.config import LoadChange
from .spec import DesignSpec

__all__ = [
    "RobustCase",
    "capture",
    "check_targets",
    "closed_loop_poles",
    "hold_power",
    "is_stable",
    "measurement_matrix",
    "payload_parameters",
    "robust_cases",
    "robust_runs",
    "target_list",
]

_ROWS = {
    "tilt_error": (-1.0, 0.0, 0.0),
    "tilt": (1.0, 0.0, 0.0),
    "tilt_rate": (0.0, 1.0, 0.0),
    "wheel_speed": (0.0, 0.0, 1.0),
}


def measurement_matrix(inputs: tuple[str, ...] | list[str]) -> np.ndarray:
    """Rows over ``[theta, theta_dot, phi_dot]``: what each named input measures (ideal)."""
    try:
        return np.array([_ROWS[name] for name in inputs], dtype=float)
    except KeyError as exc:
        raise InputError(
            f"unknown controller input (known: {', '.join(_ROWS)})", key="inputs", value=exc.args[0]
        ) from None


def _labels(controller: control.StateSpace) -> tuple[str, ...]:
    return controller_inputs(controller)


def closed_loop_poles(params: BikeParameters, controller: control.StateSpace) -> np.ndarray:
    """Eigenvalues of the linear plant (eq. 5, ``params``) in the loop with ``controller``.

    The controller's inputs are read from its ``input_labels`` (a single unnamed input is the
    tilt error); ``u = C_c x_c + D_c y``, ``y = C_m x`` (:func:`measurement_matrix`).
    """
    A, B, _, _ = plant_matrices(params)
    Cm = measurement_matrix(_labels(controller))
    Ac, Bc, Cc, Dc = (
        np.atleast_2d(np.asarray(getattr(controller, k), dtype=float)) for k in "ABCD"
    )
    n = controller.nstates
    if n == 0:
        return np.linalg.eigvals(A + B @ Dc.reshape(1, -1) @ Cm)
    top = np.hstack([A + B @ Dc @ Cm, B @ Cc])
    bottom = np.hstack([Bc @ Cm, Ac])
    return np.linalg.eigvals(np.vstack([top, bottom]))


def is_stable(params: BikeParameters, controller: control.StateSpace) -> bool:
    """The linear closed loop is asymptotically stable.

    Single-input tilt-error controllers are judged by :func:`sbtwb_sim.analysis.verdict` (which
    knows the plant's zero at s = 0 and hidden near-origin modes); others by the eigenvalues,
    every one of them stable by the project's pole classifier (:func:`sbtwb_sim.poles.classify`).
    """
    if _labels(controller) == ("tilt_error",):
        siso = control.ss(controller.A, controller.B, controller.C, controller.D)
        return verdict(linear_plant(params), siso).stable is True
    labels, _band = classify(closed_loop_poles(params, controller))
    return bool(np.all(labels == STABLE))


@dataclass(frozen=True)
class RobustCase:
    """One robustness check.

    Attributes
    ----------
    label : str
        E.g. ``"m1 +30 %, h1 -20 %, I1 +30 %"`` or ``"payload 5 kg at 0.3 m from 1 s"``.
    params : BikeParameters
        The bicycle of the run.
    payload : bool
        True for the payload run (the load goes on during the run).
    linear_params : BikeParameters
        The bicycle the linear check uses (for the payload: frame and payload combined).
    """

    label: str
    params: BikeParameters
    payload: bool
    linear_params: BikeParameters


def payload_parameters(params: BikeParameters, mass_kg: float, height_m: float) -> BikeParameters:
    """The frame with a point mass rigidly added at ``height_m``: combined m1, h1 and I1.

    ``m1' = m1 + m``, ``h1' = (m1 h1 + m h) / m1'``, ``I1' = I1 + m1 (h1 - h1')^2 + m (h - h1')^2``
    (parallel axes, about the new centre of mass), for the linear checks.
    """
    m1 = params.m1 + mass_kg
    h1 = (params.m1 * params.h1 + mass_kg * height_m) / m1
    I1 = params.I1 + params.m1 * (params.h1 - h1) ** 2 + mass_kg * (height_m - h1) ** 2
    return replace(params, m1=m1, h1=h1, I1=I1)


def _pct(x: float) -> str:
    return f"{100 * x:+.0f} %"


def robust_cases(spec: DesignSpec) -> list[RobustCase]:
    """The 8 corners of ``m1, h1, I1`` (relative spreads of ``[robustness]``) and the payload."""
    r, p = spec.robustness, spec.params
    out = []
    for sm, sh, si in itertools.product((-1, 1), repeat=3):
        q = replace(
            p, m1=p.m1 * (1 + sm * r.m1), h1=p.h1 * (1 + sh * r.h1), I1=p.I1 * (1 + si * r.I1)
        )
        label = f"m1 {_pct(sm * r.m1)}, h1 {_pct(sh * r.h1)}, I1 {_pct(si * r.I1)}"
        out.append(RobustCase(label, q, False, q))
    if r.payload_kg > 0:
        label = (
            f"payload {r.payload_kg:g} kg at {r.payload_height_m:g} m from {r.payload_add_s:g} s"
        )
        out.append(
            RobustCase(label, p, True, payload_parameters(p, r.payload_kg, r.payload_height_m))
        )
    return out


def capture(
    controller: control.StateSpace,
    spec: DesignSpec,
    *,
    name: str,
    sensor: str = "ideal",
    current_limited: bool = False,
    anti_windup: str | None = None,
    resolution_deg: float = 0.05,
    monotonic_checks: bool = False,
    progress: Callable[[float, str], None] | None = None,
) -> float:
    """The capture angle [deg] at ``spec.supply_v`` (:func:`sbtwb_sim.capture.capture_angle`).

    Parameters
    ----------
    sensor : {"ideal", "imu"}
        The sensor models.
    current_limited : bool
        Apply the spec's ``current_limit_a``.
    anti_windup : str, optional
        Defaults to the spec's.
    resolution_deg : float
        Bisection resolution [deg].
    monotonic_checks : bool
        Run the capture's monotonicity checks (4 below, 2 above) or none (cheaper).

    With the ideal sensor the loop is odd in theta, so the positive side alone is searched; with
    the IMU (its gyro bias breaks the symmetry) both signs, the capture angle the smaller.
    """
    below, above = (4, 2) if monotonic_checks else (0, 0)
    res = capture_angle(
        controller,
        name=name,
        supply_v=spec.supply_v,
        params=spec.params,
        current_limit_a=spec.current_limit_a if current_limited else None,
        resolution_deg=resolution_deg,
        checks_below=below,
        checks_above=above,
        anti_windup=anti_windup or spec.anti_windup,
        sensor=sensor,
        progress=progress,
        signs="positive" if sensor == "ideal" else "both",
    )
    return float(res.capture_angle_deg)


def hold_power(
    controller: control.StateSpace, spec: DesignSpec, *, name: str, duration_s: float = 10.0
) -> tuple[str, float]:
    """Holding the balance on the real sensors: one run from upright with the IMU and encoder.

    The bicycle starts upright and at rest at ``spec.supply_v``, the controller sees the IMU and
    encoder models (SensorConfig's defaults, seed 0) for ``duration_s`` [s]; what it spends is
    the sensors' noise and quantisation amplified by its gains.

    Returns
    -------
    tuple
        The run's outcome and its mean electrical power ``mean_power_w`` [W].
    """
    config = capture_config(
        0.0, spec.supply_v, duration_s, anti_windup=spec.anti_windup, sensor="imu"
    )
    result = loop.simulate(config, controller, name=name, params=spec.params)
    return str(result.outcome), float(result.mean_power_w)


def robust_runs(
    controller: control.StateSpace, spec: DesignSpec, *, name: str, sensor: str = "ideal"
) -> list[dict[str, object]]:
    """Every robustness run in MuJoCo: ``{"case", "outcome", "linear_stable"}`` per case."""
    r = spec.robustness
    out = []
    for case in robust_cases(spec):
        config = capture_config(
            r.tilt_deg, spec.supply_v, r.duration_s, anti_windup=spec.anti_windup, sensor=sensor
        )
        if case.payload:
            config = replace(
                config, loads=(LoadChange(r.payload_kg, r.payload_height_m, r.payload_add_s),)
            )
        result = loop.simulate(config, controller, name=name, params=case.params)
        out.append(
            {
                "case": case.label,
                "outcome": result.outcome,
                "linear_stable": is_stable(case.linear_params, controller),
            }
        )
    return out


def target_list(spec: DesignSpec) -> list[tuple[str, float, str, bool]]:
    """The spec's capture targets: ``(key, angle [deg], sensor, current limited)`` each.

    ``targets.capture_deg`` always (ideal sensors); ``capture_imu_deg`` (the IMU and encoder
    models) and ``capture_current_limit_deg`` (``actuator.current_limit_a``) when given.
    """
    t = spec.targets
    out = [("capture_deg", t.capture_deg, "ideal", False)]
    if t.capture_imu_deg is not None:
        out.append(("capture_imu_deg", t.capture_imu_deg, "imu", False))
    if t.capture_current_limit_deg is not None:
        out.append(("capture_current_limit_deg", t.capture_current_limit_deg, "ideal", True))
    return out


def check_targets(
    controller: control.StateSpace, spec: DesignSpec, *, name: str
) -> dict[str, dict[str, object]]:
    """One run from each target angle at the spec's supply (10 s, the capture search's trial).

    Returns
    -------
    dict
        Target key (``targets.KEY``'s KEY) -> ``{"target_deg", "outcome", "met"}``: the run's
        outcome and whether it is ``"balanced"`` (the capture angle is then at least the target,
        the captured starts forming one interval).
    """
    out: dict[str, dict[str, object]] = {}
    for key, target, sensor, limited in target_list(spec):
        config = capture_config(
            target,
            spec.supply_v,
            10.0,
            anti_windup=spec.anti_windup,
            sensor=sensor,
            current_limit_a=spec.current_limit_a if limited else None,
        )
        outcome = loop.simulate(config, controller, name=name, params=spec.params).outcome
        out[key] = {"target_deg": target, "outcome": outcome, "met": outcome == "balanced"}
    return out
