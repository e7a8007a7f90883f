"""The closed-loop verdict: stable, unstable or marginal, with hidden modes handled explicitly.

The loop of eq. (7) with the plant has an exact cancellation: the plant's zero at s = 0 (a
constant voltage spins the flywheel at a constant speed with no torque on the frame) meets a
controller pole at s = 0. The closed-loop matrix therefore has an eigenvalue at about 1e-14 whose
sign is round-off. The verdict never rests on such a root:

1. Every closed-loop eigenvalue that the project's one pole classifier
   (:func:`sbtwb_sim.poles.classify`) calls *marginal* is *on the axis*: a simple eigenvalue
   with ``|Re lambda| <= band_rel * max(1, max |lambda|)`` (default ``band_rel = 1e-8``), or one
   of a cluster (a possibly defective, round-off-split group) within
   ``100 sqrt(eps) max(1, max |lambda|)`` of the axis.
2. Each on-axis mode is tested with the spectral projector ``v u^H / (u^H v)`` (right and left
   eigenvectors; the test is independent of the state coordinates): its amplitude in theta(t)
   per radian of initial tilt and per unit impulse of w (the modal residues). Residues below
   ``hidden_tol`` (default 1e-6) mean the mode does not show in the tilt: a *hidden marginal
   mode*. Its residues in U are reported too (the flywheel-speed drift is visible in the
   voltage: a constant voltage holds the flywheel at a constant speed).
3. The other modes are judged: any with ``Re > 0`` makes the loop unstable; if none, an
   on-axis mode that shows in theta makes the loop marginal (``stable = None``); otherwise the
   loop is stable, and the hidden modes are listed.

The printed Table II controllers put their near-origin pair at about +-1e-8 j (their rounded
coefficients ``... - 7.028e-12 s - 9.88e-14`` stand for a double pole at 0). Those controller
poles are inside the band and are reported as ``controller_axis_poles``; in the closed loop one
of the pair becomes a real mode at ~1e-17 that is hidden from theta (the cancellation with the
plant's zero, up to the rounding) and the other is moved into the left half-plane by the loop's
integral action. Both facts are checked, not assumed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg

from ..poles import AXIS_BAND_REL, MARGINAL, UNSTABLE, classify
from .feedback import closed_loop
from .response import initial_state

__all__ = ["BAND_REL", "HIDDEN_TOL", "AxisMode", "Verdict", "verdict"]

BAND_REL = AXIS_BAND_REL
"""Default relative half-width of the simple axis band (:data:`sbtwb_sim.poles.AXIS_BAND_REL`)."""

HIDDEN_TOL = 1e-6
"""Default threshold on the tilt residues below which an on-axis mode is hidden from theta."""


@dataclass
class AxisMode:
    """A closed-loop mode within the band of the imaginary axis.

    Attributes
    ----------
    pole : complex
        The eigenvalue [1/s].
    hidden : bool
        True when it does not show in theta (both tilt residues below the tolerance).
    reason : str
        Why it is hidden (or why it is not), in words, with the numbers.
    theta_per_theta0 : float
        ``|C_theta P x0|`` for a unit initial tilt: the mode's amplitude in theta [rad/rad].
    theta_per_w : float
        ``|C_theta P B|``: the mode's amplitude in theta per unit impulse of w [1/s].
    voltage_per_theta0 : float
        The mode's amplitude in U per radian of initial tilt [V/rad].
    voltage_per_w : float
        The mode's amplitude in U per unit impulse of w [V/(rad s)].
    plant_direction : dict
        The plant part of its eigenvector, normalised to the largest entry (state name: value).
    """

    pole: complex
    hidden: bool
    reason: str
    theta_per_theta0: float
    theta_per_w: float
    voltage_per_theta0: float
    voltage_per_w: float
    plant_direction: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        """A JSON-friendly dict."""
        return {
            "pole": self.pole,
            "hidden": self.hidden,
            "reason": self.reason,
            "theta_per_theta0": self.theta_per_theta0,
            "theta_per_w": self.theta_per_w,
            "voltage_per_theta0": self.voltage_per_theta0,
            "voltage_per_w": self.voltage_per_w,
            "plant_direction": self.plant_direction,
        }


@dataclass
class Verdict:
    """The closed loop's verdict.

    Attributes
    ----------
    stable : bool or None
        True: every judged mode is in the open left half-plane (hidden marginal modes aside).
        False: a judged mode has ``Re > 0``. None: marginal (an on-axis mode shows in theta).
    label : str
        ``"stable"``, ``"unstable"`` or ``"marginal"``.
    poles : ndarray
        All closed-loop eigenvalues [1/s].
    judged_poles : ndarray
        The eigenvalues outside the band, on which the verdict rests.
    hidden_modes : list of AxisMode
        On-axis modes that do not show in theta (for eq. 7: the flywheel-speed drift).
    axis_modes : list of AxisMode
        Every on-axis mode (hidden or not).
    unstable_poles : ndarray
        Judged eigenvalues with ``Re > 0``.
    band : float
        The axis band's widest (cluster) half-width [1/s].
    max_real_part : float
        The largest real part of the judged poles [1/s] (negative: the slowest decay rate).
    plant_axis_zeros, controller_axis_poles : ndarray
        The plant's zeros and the controller's poles within the band (the cancellation).
    text : str
        The verdict in one or two sentences.
    """

    stable: bool | None
    label: str
    poles: np.ndarray = field(repr=False)
    judged_poles: np.ndarray = field(repr=False)
    hidden_modes: list[AxisMode]
    axis_modes: list[AxisMode] = field(repr=False)
    unstable_poles: np.ndarray
    band: float
    max_real_part: float
    plant_axis_zeros: np.ndarray = field(repr=False)
    controller_axis_poles: np.ndarray = field(repr=False)
    text: str = ""

    def to_dict(self) -> dict[str, object]:
        """A JSON-friendly dict."""
        return {
            "stable": self.stable,
            "label": self.label,
            "text": self.text,
            "band": self.band,
            "max_real_part": self.max_real_part,
            "poles": _sorted(self.poles),
            "judged_poles": _sorted(self.judged_poles),
            "unstable_poles": _sorted(self.unstable_poles),
            "hidden_modes": [m.to_dict() for m in self.hidden_modes],
            "axis_modes": [m.to_dict() for m in self.axis_modes],
            "plant_axis_zeros": _sorted(self.plant_axis_zeros),
            "controller_axis_poles": _sorted(self.controller_axis_poles),
        }


def _sorted(values: np.ndarray) -> list[complex]:
    arr = np.asarray(values, dtype=complex)
    return [complex(z) for z in arr[np.lexsort((arr.imag, arr.real))]]


def _fmt(z: complex) -> str:
    z = complex(z)
    if abs(z.imag) <= 1e-300:
        return f"{z.real:.4g}"
    return f"{z.real:.4g}{z.imag:+.4g}j"


def _plant_zeros(plant: control.StateSpace) -> np.ndarray:
    try:
        return np.asarray(plant.zeros(), dtype=complex)
    except Exception:  # pragma: no cover - slycot missing or degenerate system
        return np.array([], dtype=complex)


def _direction(vp: np.ndarray, labels: list[str]) -> dict[str, float]:
    """The plant part of an eigenvector, normalised to its largest entry (state name: value)."""
    big = np.max(np.abs(vp)) if vp.size else 0.0
    if not big > 0:
        return {}
    return {labels[k]: float((vp[k] / vp[np.argmax(np.abs(vp))]).real) for k in range(vp.size)}


def _hidden_reason(
    th_x0: float,
    th_w: float,
    u_x0: float,
    u_w: float,
    hidden_tol: float,
    direction: dict[str, float],
    plant_axis_zeros: np.ndarray,
    controller_axis_poles: np.ndarray,
) -> str:
    """Why an on-axis mode is hidden from theta, in words, with the numbers."""
    reason = (
        f"unobservable from theta: its amplitude in theta is {th_x0:.2g} rad per rad "
        f"of initial tilt and {th_w:.2g} per unit impulse of w (tolerance "
        f"{hidden_tol:g})"
    )
    if plant_axis_zeros.size and controller_axis_poles.size:
        reason += (
            "; the plant's zero(s) at s = "
            + ", ".join(_fmt(z) for z in plant_axis_zeros)
            + " and the controller's pole(s) at s = "
            + ", ".join(_fmt(p) for p in controller_axis_poles)
            + ", all within the band, cancel in the loop"
        )
    if "phi_dot" in direction and abs(direction.get("phi_dot", 0.0)) >= 0.999:
        reason += (
            "; its plant part is the flywheel speed phi_dot alone (theta = theta_dot = "
            "0): the flywheel-speed drift, a constant flywheel speed held by a constant "
            "voltage"
        )
    reason += (
        f"; its amplitude in U is {u_x0:.2g} V per rad of initial tilt and {u_w:.2g} "
        "per unit impulse of w"
    )
    return reason


@dataclass(frozen=True)
class _Modal:
    """What every on-axis mode's test needs: the closed loop, its eigenvectors, the context."""

    B: np.ndarray
    C: np.ndarray
    x0: np.ndarray
    nplant: int
    labels: list[str]
    band: float
    hidden_tol: float
    plant_axis_zeros: np.ndarray
    controller_axis_poles: np.ndarray


def _axis_mode(lam: complex, v: np.ndarray, u: np.ndarray, ctx: _Modal) -> AxisMode:
    """Test one on-axis mode with its spectral projector ``v u^H / (u^H v)``."""
    denom = np.vdot(u, v)  # u^H v
    if abs(denom) < 1e-300:
        denom = 1e-300
    amp_x0 = np.vdot(u, ctx.x0) / denom
    amp_w = np.vdot(u, ctx.B) / denom
    out = ctx.C @ v
    th_x0, th_w = abs(out[0] * amp_x0), abs(out[0] * amp_w)
    u_x0, u_w = abs(out[1] * amp_x0), abs(out[1] * amp_w)
    direction = _direction(v[: ctx.nplant], ctx.labels)
    hidden = th_x0 <= ctx.hidden_tol and th_w <= ctx.hidden_tol
    if hidden:
        reason = _hidden_reason(
            th_x0,
            th_w,
            u_x0,
            u_w,
            ctx.hidden_tol,
            direction,
            ctx.plant_axis_zeros,
            ctx.controller_axis_poles,
        )
    else:
        reason = (
            f"within the band |Re| <= {ctx.band:.2g} of the imaginary axis and visible in theta "
            f"({th_x0:.3g} rad per rad of initial tilt, {th_w:.3g} per unit impulse of w): "
            "marginal, its sign is not judged"
        )
    return AxisMode(
        pole=lam,
        hidden=bool(hidden),
        reason=reason,
        theta_per_theta0=float(th_x0),
        theta_per_w=float(th_w),
        voltage_per_theta0=float(u_x0),
        voltage_per_w=float(u_w),
        plant_direction=direction,
    )


def _judgement(
    unstable: np.ndarray,
    axis_modes: list[AxisMode],
    max_re: float,
    controller_axis_poles: np.ndarray,
) -> tuple[bool | None, str, str]:
    """``stable``, ``label`` and ``text`` from the judged poles and the on-axis modes."""
    hidden_modes = [m for m in axis_modes if m.hidden]
    visible_axis = [m for m in axis_modes if not m.hidden]
    if unstable.size:
        stable: bool | None = False
        label = "unstable"
        text = (
            f"unstable: {unstable.size} closed-loop pole(s) in the right half-plane, "
            + ", ".join(_fmt(p) for p in _sorted(unstable)[::-1][:4])
            + (" ..." if unstable.size > 4 else "")
        )
    elif visible_axis:
        stable, label = None, "marginal"
        text = "marginal: on-axis mode(s) visible in theta at " + ", ".join(
            _fmt(m.pole) for m in visible_axis
        )
    else:
        stable, label = True, "stable"
        text = f"stable: every judged closed-loop pole has Re <= {max_re:.4g}"
    if hidden_modes:
        text += "; hidden marginal mode(s) at " + ", ".join(_fmt(m.pole) for m in hidden_modes)
        text += " (not judged: unobservable from theta"
        if any("flywheel-speed" in m.reason for m in hidden_modes):
            text += ", the flywheel-speed drift"
        text += ")"
    if controller_axis_poles.size:
        text += "; controller poles within the band: " + ", ".join(
            _fmt(p) for p in _sorted(controller_axis_poles)
        )
    return stable, label, text


def verdict(
    plant: control.StateSpace,
    controller: control.StateSpace,
    *,
    band_rel: float = BAND_REL,
    hidden_tol: float = HIDDEN_TOL,
) -> Verdict:
    """Judge the closed loop ``u = R(s)(w - y)``, handling on-axis (hidden) modes explicitly.

    Parameters
    ----------
    plant, controller : control.StateSpace
        Continuous time: the SISO plant and a controller fed by measured signals (see
        :func:`sbtwb_sim.analysis.closed_loop`).
    band_rel : float
        Relative half-width of the band around the imaginary axis (module docstring).
    hidden_tol : float
        Tilt residue below which an on-axis mode counts as hidden from theta.

    Returns
    -------
    Verdict
    """
    cl = closed_loop(plant, controller)
    A = np.asarray(cl.A, dtype=float)
    evals, vl, vr = scipy.linalg.eig(A, left=True, right=True)
    pole_labels, pole_band = classify(evals, band_rel)
    band = pole_band.cluster
    axis = pole_labels == MARGINAL
    p_zeros = _plant_zeros(plant)
    r_poles = np.asarray(controller.poles(), dtype=complex)
    ctx = _Modal(
        B=np.asarray(cl.B, dtype=float)[:, 0],
        C=np.asarray(cl.C, dtype=float),
        x0=np.concatenate([initial_state(plant, 1.0), np.zeros(controller.nstates)]),
        nplant=plant.nstates,
        labels=list(plant.state_labels),
        band=band,
        hidden_tol=hidden_tol,
        plant_axis_zeros=p_zeros[np.abs(p_zeros) <= band],
        controller_axis_poles=r_poles[classify(r_poles, band_rel)[0] == MARGINAL],
    )
    axis_modes = [
        _axis_mode(complex(evals[i]), vr[:, i], vl[:, i], ctx)
        for i in np.flatnonzero(axis)
        if not complex(evals[i]).imag < -band  # report each complex pair once
    ]
    judged = evals[~axis]
    unstable = evals[pole_labels == UNSTABLE]
    max_re = float(np.max(judged.real)) if judged.size else float("nan")
    stable, label, text = _judgement(unstable, axis_modes, max_re, ctx.controller_axis_poles)
    return Verdict(
        stable=stable,
        label=label,
        poles=evals,
        judged_poles=judged,
        hidden_modes=[m for m in axis_modes if m.hidden],
        axis_modes=axis_modes,
        unstable_poles=unstable,
        band=band,
        max_real_part=max_re,
        plant_axis_zeros=ctx.plant_axis_zeros,
        controller_axis_poles=ctx.controller_axis_poles,
        text=text,
    )
