"""The nonlinear simulation against the linear model: the report of ``sbtwb validate``.

For each controller the MuJoCo run of ``scenarios/paper_initial_tilt.toml`` (theta0 = 1 deg, ideal
actuator and sensor, 1 kHz Tustin loop, 0.5 ms physics) is compared with the LTI closed-loop
prediction of :func:`sbtwb_sim.analysis.initial_tilt_response` (eq. 5 with the continuous
controller, exact at the samples) on the same time grid. The figure of merit is the normalised RMS
error over the 5 s window::

    NRMS = sqrt(mean((theta_mujoco(t_k) - theta_linear(t_k))^2)) / max_k |theta_linear(t_k)|

(the linear prediction's peak, which is theta0 for these loops). The target is NRMS <= 1 %. The
same comparison is repeated with the 15 V supply (``scenarios/initial_tilt_15v.toml``), where
the linear model is no longer the right reference wherever U saturates: that NRMS measures how far
the limit moves the response. A run that falls is compared over the samples it has.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import control
import numpy as np

from ..plant import BikeParameters, linear_plant
from .config import SimConfig

__all__ = [
    "NRMS_TARGET",
    "PROJECT_BT4",
    "VALIDATION_CONTROLLERS",
    "Comparison",
    "compare",
    "normalized_rms_error",
    "validation_controller",
]

NRMS_TARGET = 0.01
"""The issue's acceptance bound on the normalised RMS error (1 %)."""

PROJECT_BT4 = "project_bt4"
"""Name of the project's own balanced-truncation 4th-order reduction of paper_r15."""

VALIDATION_CONTROLLERS: tuple[str, ...] = ("paper_r15", "paper_dpp5", "paper_dpp4", PROJECT_BT4)
"""The controllers of the validation: R15, DPP5, DPP4 and the project's own BT4."""


def validation_controller(name: str) -> control.StateSpace:
    """A controller by name: a file of ``controllers/``, or :data:`PROJECT_BT4`.

    ``project_bt4`` is ``reduction.reduce(controllers.load("paper_r15"), 4, method="balanced")``:
    the unstable and marginal poles kept exactly, the stable part balanced-truncated (SLICOT).
    """
    from .. import controllers

    if name == PROJECT_BT4:
        from ..reduction import reduce

        system = reduce(controllers.load("paper_r15"), 4, method="balanced")
        return control.ss(system.A, system.B, system.C, system.D, name=PROJECT_BT4)
    return controllers.load(name)


def normalized_rms_error(simulated: np.ndarray, linear: np.ndarray) -> float:
    """``rms(simulated - linear) / max|linear|`` over the common samples (inf if not finite)."""
    simulated = np.asarray(simulated, dtype=float)
    linear = np.asarray(linear, dtype=float)[: simulated.size]
    peak = float(np.max(np.abs(linear)))
    diff = simulated[: linear.size] - linear
    if not (np.all(np.isfinite(diff)) and peak > 0):
        return math.inf
    return float(np.sqrt(np.mean(diff**2)) / peak)


@dataclass
class Comparison:
    """One controller's MuJoCo run against its linear prediction.

    Attributes
    ----------
    controller : str
        Its name.
    supply_v : float or None
        The supply limit of the MuJoCo run [V] (None: unlimited).
    outcome : str
        The MuJoCo run's outcome.
    nrms : float
        Normalised RMS error (module docstring) over ``window_s``.
    window_s : float
        Length of the compared window [s] (shorter than the duration if the bike fell).
    linear_peak_tilt_deg, sim_peak_tilt_deg : float
        max |theta| of the prediction and of the run [deg].
    linear_peak_voltage_v, sim_peak_voltage_v : float
        max |U| of the prediction and of the run (applied voltage) [V].
    saturated_fraction : float
        Share of the run's samples at the supply limit.
    linear_stable : bool
        The linear closed loop's verdict (:func:`sbtwb_sim.analysis.verdict`): stable once the
        hidden on-axis mode of the plant-zero / controller-pole cancellation is set aside; a root
        at 1e-15 decides nothing.
    time_s, sim_tilt_rad, linear_tilt_rad, sim_voltage_v, linear_voltage_v : ndarray
        The compared series (MuJoCo's samples; the prediction on the same grid).
    """

    controller: str
    supply_v: float | None
    outcome: str
    nrms: float
    window_s: float
    linear_peak_tilt_deg: float
    sim_peak_tilt_deg: float
    linear_peak_voltage_v: float
    sim_peak_voltage_v: float
    saturated_fraction: float
    linear_stable: bool
    time_s: np.ndarray = field(repr=False)
    sim_tilt_rad: np.ndarray = field(repr=False)
    linear_tilt_rad: np.ndarray = field(repr=False)
    sim_voltage_v: np.ndarray = field(repr=False)
    linear_voltage_v: np.ndarray = field(repr=False)

    @property
    def passes(self) -> bool:
        """NRMS within :data:`NRMS_TARGET`."""
        return self.nrms <= NRMS_TARGET

    def summary(self) -> dict[str, object]:
        """The figures without the series (for JSON)."""
        return {
            "controller": self.controller,
            "supply_v": self.supply_v,
            "outcome": self.outcome,
            "nrms": self.nrms,
            "nrms_target": NRMS_TARGET,
            "passes": self.passes,
            "window_s": self.window_s,
            "linear_peak_tilt_deg": self.linear_peak_tilt_deg,
            "sim_peak_tilt_deg": self.sim_peak_tilt_deg,
            "linear_peak_voltage_v": self.linear_peak_voltage_v,
            "sim_peak_voltage_v": self.sim_peak_voltage_v,
            "saturated_fraction": self.saturated_fraction,
            "linear_stable": self.linear_stable,
        }


def paper_config(supply_v: float | None = None, anti_windup: str | None = None) -> SimConfig:
    """The validation experiment: ``scenarios/paper_initial_tilt.toml`` with the given supply
    (and anti-windup scheme; None keeps the file's)."""
    from .scenario import load_scenario

    config = replace(load_scenario("paper_initial_tilt").config, supply_v=supply_v)
    return config if anti_windup is None else replace(config, anti_windup=anti_windup)


def compare(
    name: str,
    system: control.StateSpace,
    *,
    config: SimConfig | None = None,
    params: BikeParameters | None = None,
    simulate: Callable[..., object] | None = None,
) -> Comparison:
    """Run one controller in MuJoCo and compare theta(t) with the linear closed loop.

    Parameters
    ----------
    name : str
        The controller's name.
    system : control.StateSpace
        Continuous-time controller, input e [rad], output U [V].
    config : SimConfig, optional
        The experiment; default :func:`paper_config` (ideal actuator).
    params : BikeParameters, optional
        The bicycle, for both models (Table I by default).
    simulate : callable, optional
        Replaces :func:`sbtwb_sim.sim.loop.simulate`.
    """
    from ..analysis import initial_tilt_response

    if simulate is None:
        from .loop import simulate as simulate_loop

        simulate = simulate_loop
    cfg = config or paper_config()
    run = simulate(cfg, system, name=name, params=params)
    dt = 1.0 / cfg.loop_rate_hz
    plant = linear_plant(params)
    lin = initial_tilt_response(plant, system, math.radians(cfg.theta0_deg), cfg.duration_s, dt)
    t = np.asarray(run.time_s, dtype=float)  # type: ignore[attr-defined]
    lin_tilt = np.interp(t, lin.time_s, lin.tilt_rad)
    lin_u = np.interp(t, lin.time_s, lin.voltage_v)
    sim_tilt = np.asarray(run.tilt_rad, dtype=float)  # type: ignore[attr-defined]
    from ..analysis import verdict

    judged = verdict(plant, system)
    with np.errstate(over="ignore", invalid="ignore"):
        lin_peak_u = float(np.max(np.abs(lin_u))) if np.all(np.isfinite(lin_u)) else math.inf
    return Comparison(
        controller=name,
        supply_v=cfg.supply_v,
        outcome=run.outcome,  # type: ignore[attr-defined]
        nrms=normalized_rms_error(sim_tilt, lin_tilt),
        window_s=float(t[-1] - t[0]) if t.size else 0.0,
        linear_peak_tilt_deg=math.degrees(float(np.max(np.abs(lin_tilt)))),
        sim_peak_tilt_deg=float(run.max_abs_tilt_deg),  # type: ignore[attr-defined]
        linear_peak_voltage_v=lin_peak_u,
        sim_peak_voltage_v=float(run.max_abs_voltage_v),  # type: ignore[attr-defined]
        saturated_fraction=float(run.saturated_fraction),  # type: ignore[attr-defined]
        linear_stable=judged.stable is True,
        time_s=t,
        sim_tilt_rad=sim_tilt,
        linear_tilt_rad=lin_tilt,
        sim_voltage_v=np.asarray(run.voltage_applied_v, dtype=float),  # type: ignore[attr-defined]
        linear_voltage_v=lin_u,
    )


def plot_comparison(
    ideal: Comparison, limited: Comparison | None, path: str, *, title: str = ""
) -> None:
    """PNG overlay: theta (deg), MuJoCo - linear (deg) and U (V); one column per supply."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = [ideal] if limited is None else [ideal, limited]
    fig, axes = plt.subplots(3, len(cols), figsize=(6 * len(cols), 8), sharex=True, squeeze=False)
    for j, cmp in enumerate(cols):
        supply = "unlimited U" if cmp.supply_v is None else f"{cmp.supply_v:g} V supply"
        ax_t, ax_e, ax_u = axes[:, j]
        t = cmp.time_s
        ax_t.plot(t, np.degrees(cmp.linear_tilt_rad), "k-", lw=2.2, label="linear (eq. 5)")
        ax_t.plot(t, np.degrees(cmp.sim_tilt_rad), "C0--", lw=1.4, label=f"MuJoCo ({cmp.outcome})")
        err = np.degrees(cmp.sim_tilt_rad - cmp.linear_tilt_rad)
        ax_e.plot(t, err, "C3-", lw=1.0, label=f"NRMS {100 * cmp.nrms:.3g} %")
        ax_u.plot(t, cmp.linear_voltage_v, "k-", lw=2.2, label="linear")
        ax_u.plot(t, cmp.sim_voltage_v, "C0--", lw=1.4, label="MuJoCo (applied)")
        if cmp.supply_v is not None:
            for sign in (1, -1):
                ax_u.axhline(sign * cmp.supply_v, color="0.5", lw=0.8, ls=":")
        ax_t.set_title(supply)
        ax_t.set_ylabel("theta [deg]")
        ax_e.set_ylabel("MuJoCo - linear [deg]")
        ax_u.set_ylabel("U [V]")
        ax_u.set_xlabel("t [s]")
        for ax in (ax_t, ax_e, ax_u):
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(title or ideal.controller)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def capture_at(
    name: str,
    supply_v: float | None,
    anti_windup: str = "conditioning",
    current_limit_a: float | None = None,
) -> object:
    """The capture angle of a validation controller (by name; picklable for a process pool)."""
    from .capture import capture_angle

    return capture_angle(
        validation_controller(name),
        name=name,
        supply_v=supply_v,
        anti_windup=anti_windup,
        params=BikeParameters(current_limit_a=current_limit_a),
    )
