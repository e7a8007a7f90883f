"""The nonlinear simulation against the linear model: the report of ``sbtwb validate``.

For each controller the MuJoCo run of ``scenarios/paper_initial_tilt.toml`` (theta0 = 1 deg, ideal
actuator and sensor, 1 kHz Tustin loop, 0.5 ms physics) is compared on its own samples with two
linear predictions:

- **the discrete-time linear loop** (:func:`discrete_loop_response`): the plant of eq. (5)
  discretised by zero-order hold at the loop rate (MuJoCo's ``ctrl`` is held over the period),
  the *same* discretised controller the loop runs (:func:`sbtwb_sim.discrete.discretize` with
  the config's rate and method) and the same ``delay_samples``. This is the model MuJoCo should
  reproduce up to the plant's nonlinearity at 1 deg and the integrator, so the check is
  :data:`DISCRETE_NRMS_TARGET` = 1e-5, far below what a whole extra sample of delay or I1 off
  by 10 % in MuJoCo only produces (the report of ``sbtwb validate`` states both).
- **the continuous closed loop** (:func:`sbtwb_sim.analysis.initial_tilt_response`, eq. 5 with
  the continuous controller, exact at the samples): the paper's model. Its NRMS (mostly the
  Tustin discretisation and the sample-and-hold) is reported against the former 1 % figure
  (:data:`CONTINUOUS_NRMS_REFERENCE`); it is not the check, because a 1 % band cannot tell a
  modelling error from the discretisation (both faults above stay inside it).

The figure of merit is the normalised RMS error over the 5 s window::

    NRMS = sqrt(mean((theta_mujoco(t_k) - theta_linear(t_k))^2)) / max_k |theta_linear(t_k)|

(the linear prediction's peak, which is theta0 for these loops). The same comparisons are repeated
with the 15 V supply (``scenarios/initial_tilt_15v.toml``) against the same unlimited linear
predictions, where the linear model is no longer the right reference wherever U saturates: those
NRMS values measure how far the limit moves the response and are not checked. A run that falls is
compared over the samples it has.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import control
import numpy as np
import scipy.signal

from .. import controllers, loop
from ..analysis import initial_tilt_response, verdict
from ..analysis.response import initial_state
from ..capture import capture_angle
from ..discrete import discretize
from ..plant import BikeParameters, linear_plant
from ..plotting import pyplot, save_png
from ..reduction import reduce
from ..settings import DEFAULT_ANTI_WINDUP
from ..sim.config import SimConfig
from ..sim.scenario import load_scenario

__all__ = [
    "CONTINUOUS_NRMS_REFERENCE",
    "DISCRETE_NRMS_TARGET",
    "PROJECT_BT4",
    "VALIDATION_CONTROLLERS",
    "Comparison",
    "compare",
    "discrete_loop_response",
    "normalized_rms_error",
    "validation_controller",
]

DISCRETE_NRMS_TARGET = 1e-5
"""The check: NRMS of MuJoCo against the discrete-time linear loop."""

CONTINUOUS_NRMS_REFERENCE = 0.01
"""The former 1 % bound against the continuous model, kept as a reported reference figure."""

PROJECT_BT4 = "project_bt4"
"""Name of the project's own balanced-truncation 4th-order reduction of paper_r15."""

VALIDATION_CONTROLLERS: tuple[str, ...] = ("paper_r15", "paper_dpp5", "paper_dpp4", PROJECT_BT4)
"""The controllers of the validation: R15, DPP5, DPP4 and the project's own BT4."""


def validation_controller(name: str) -> control.StateSpace:
    """A controller by name: a file of ``controllers/``, or :data:`PROJECT_BT4`.

    ``project_bt4`` is ``reduction.reduce(controllers.load("paper_r15"), 4, method="balanced")``:
    the unstable and marginal poles kept exactly, the stable part balanced-truncated (SLICOT).
    """
    if name == PROJECT_BT4:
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


def discrete_loop_response(
    plant: control.StateSpace, controller: control.StateSpace, config: SimConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The discrete-time linear loop the MuJoCo loop implements, from ``config.theta0_deg``.

    Sample ``k`` (``t_k = k T``, ``T = 1 / loop_rate_hz``): ``theta_k = C x_k`` (ideal sensor),
    ``e_k = -theta_k``, ``u_k = Cc xc_k + Dc e_k``, ``xc_{k+1} = Ac xc_k + Bc e_k`` (the
    controller discretised exactly as the loop does it), the applied voltage ``v_k = u_k`` or
    ``u_{k-1}`` with ``delay_samples = 1`` (0 at k = 0), held over the period:
    ``x_{k+1} = Ad x_k + Bd v_k`` with ``(Ad, Bd)`` the zero-order hold of the plant. No supply
    limit. The plant and the controller start at rest, the plant tilted by theta0.

    Parameters
    ----------
    plant : control.StateSpace
        The linear plant (eq. 5), input U [V], output theta [rad], D = 0.
    controller : control.StateSpace
        Continuous-time controller, input e [rad], output U [V].
    config : SimConfig
        ``theta0_deg``, ``duration_s``, ``loop_rate_hz``, ``discretization``, ``delay_samples``.

    Returns
    -------
    time_s, tilt_rad, voltage_v : ndarray
        The samples ``t_k`` [s], ``theta_k`` [rad] and ``v_k`` [V], ``k = 0 .. N-1`` with
        ``N = round(duration_s / T) + 1`` (the loop's count).
    """
    period = 1.0 / float(config.loop.loop_rate_hz)
    count = round(float(config.duration_s) / period) + 1
    A, B, C = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (plant.A, plant.B, plant.C))
    if np.any(np.asarray(plant.D, dtype=float) != 0.0):
        raise ValueError("the plant must have D = 0 (theta does not respond to U instantly)")
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, C, np.zeros((1, 1))), period, method="zoh")
    dc = discretize(controller, config.loop.loop_rate_hz, config.loop.discretization)
    n, m = A.shape[0], dc.order
    delay = config.loop.delay_samples == 1
    # closed loop on z = [x; xc; u_prev]: one matrix per sample
    size = n + m + (1 if delay else 0)
    M = np.zeros((size, size))
    out = np.zeros((2, size))  # rows: theta_k, v_k
    Dc = float(dc.D[0, 0])
    u_row = np.zeros(size)  # u_k = Cc xc_k - Dc C x_k
    u_row[:n] = -Dc * C[0]
    u_row[n : n + m] = dc.C[0]
    v_row = np.zeros(size)
    if delay:
        v_row[-1] = 1.0
        M[-1] = u_row
    else:
        v_row = u_row
    M[:n, :n] = Ad
    M[:n] += np.outer(Bd[:, 0], v_row)
    M[n : n + m, n : n + m] = dc.A
    M[n : n + m, :n] = -np.outer(dc.B[:, 0], C[0])
    out[0, :n] = C[0]
    out[1] = v_row
    z = np.zeros(size)
    z[:n] = initial_state(plant, math.radians(float(config.theta0_deg)))
    states = np.empty((count, size))
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(count):
            states[k] = z
            z = M @ z
        tilt, volts = out @ states.T
    return np.arange(count) * period, tilt, volts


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
    nrms_discrete : float
        Normalised RMS error (module docstring) against the discrete-time linear loop over
        ``window_s``: the check (:data:`DISCRETE_NRMS_TARGET`).
    nrms_continuous : float
        The same against the continuous closed loop (reported, against
        :data:`CONTINUOUS_NRMS_REFERENCE`).
    window_s : float
        Length of the compared window [s] (shorter than the duration if the bike fell).
    linear_peak_tilt_deg, sim_peak_tilt_deg : float
        max |theta| of the continuous prediction and of the run [deg].
    linear_peak_voltage_v, sim_peak_voltage_v : float
        max |U| of the prediction and of the run (applied voltage) [V].
    saturated_fraction : float
        Share of the run's samples at the supply limit.
    linear_stable : bool
        The linear closed loop's verdict (:func:`sbtwb_sim.analysis.verdict`): stable once the
        hidden on-axis mode of the plant-zero / controller-pole cancellation is set aside; a root
        at 1e-15 decides nothing.
    time_s, sim_tilt_rad, linear_tilt_rad, sim_voltage_v, linear_voltage_v : ndarray
        The compared series (MuJoCo's samples; the continuous prediction on the same grid).
    discrete_tilt_rad : ndarray
        The discrete-time linear loop's theta on the same samples.
    """

    controller: str
    supply_v: float | None
    outcome: str
    nrms_discrete: float
    nrms_continuous: float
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
    discrete_tilt_rad: np.ndarray = field(repr=False)

    @property
    def passes(self) -> bool:
        """NRMS against the discrete-time linear loop within :data:`DISCRETE_NRMS_TARGET`."""
        return self.nrms_discrete <= DISCRETE_NRMS_TARGET

    @property
    def within_continuous_reference(self) -> bool:
        """NRMS against the continuous model within :data:`CONTINUOUS_NRMS_REFERENCE` (1 %)."""
        return self.nrms_continuous <= CONTINUOUS_NRMS_REFERENCE

    def summary(self) -> dict[str, object]:
        """The figures without the series (for JSON)."""
        return {
            "controller": self.controller,
            "supply_v": self.supply_v,
            "outcome": self.outcome,
            "nrms_discrete": self.nrms_discrete,
            "nrms_discrete_target": DISCRETE_NRMS_TARGET,
            "passes": self.passes,
            "nrms_continuous": self.nrms_continuous,
            "nrms_continuous_reference": CONTINUOUS_NRMS_REFERENCE,
            "within_continuous_reference": self.within_continuous_reference,
            "window_s": self.window_s,
            "linear_peak_tilt_deg": self.linear_peak_tilt_deg,
            "sim_peak_tilt_deg": self.sim_peak_tilt_deg,
            "linear_peak_voltage_v": self.linear_peak_voltage_v,
            "sim_peak_voltage_v": self.sim_peak_voltage_v,
            "saturated_fraction": self.saturated_fraction,
            "linear_stable": self.linear_stable,
        }


def paper_config(
    supply_v: float | None = None,
    anti_windup: str | None = None,
    current_limit_a: float | None = None,
) -> SimConfig:
    """The validation experiment: ``scenarios/paper_initial_tilt.toml`` with the given supply
    (and anti-windup scheme, None keeping the file's; and the driver's current limit [A])."""
    config = load_scenario("paper_initial_tilt").config
    settings = replace(config.loop, supply_v=supply_v, current_limit_a=current_limit_a)
    if anti_windup is not None:
        settings = replace(settings, anti_windup=anti_windup)
    return replace(config, loop=settings)


def compare(
    name: str,
    system: control.StateSpace,
    *,
    config: SimConfig | None = None,
    params: BikeParameters | None = None,
    simulate: Callable[..., object] | None = None,
) -> Comparison:
    """Run one controller in MuJoCo and compare theta(t) with the discrete and continuous loops.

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
        Replaces :func:`sbtwb_sim.loop.simulate` (the tests use it to put a fault into the
        MuJoCo run only).
    """
    simulate = simulate or loop.simulate
    cfg = config or paper_config()
    run = simulate(cfg, system, name=name, params=params)
    dt = 1.0 / cfg.loop.loop_rate_hz
    plant = linear_plant(params)
    lin = initial_tilt_response(plant, system, math.radians(cfg.theta0_deg), cfg.duration_s, dt)
    t = np.asarray(run.time_s, dtype=float)  # type: ignore[attr-defined]
    lin_tilt = np.interp(t, lin.time_s, lin.tilt_rad)
    lin_u = np.interp(t, lin.time_s, lin.voltage_v)
    sim_tilt = np.asarray(run.tilt_rad, dtype=float)  # type: ignore[attr-defined]
    _, disc_tilt, _ = discrete_loop_response(plant, system, cfg)
    disc_tilt = disc_tilt[: t.size]
    judged = verdict(plant, system)
    with np.errstate(over="ignore", invalid="ignore"):
        lin_peak_u = float(np.max(np.abs(lin_u))) if np.all(np.isfinite(lin_u)) else math.inf
    return Comparison(
        controller=name,
        supply_v=cfg.loop.supply_v,
        outcome=run.outcome,  # type: ignore[attr-defined]
        nrms_discrete=normalized_rms_error(sim_tilt, disc_tilt),
        nrms_continuous=normalized_rms_error(sim_tilt, lin_tilt),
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
        discrete_tilt_rad=disc_tilt,
    )


def plot_comparison(
    ideal: Comparison, limited: Comparison | None, path: str, *, title: str = ""
) -> None:
    """PNG overlay: theta (deg), MuJoCo - linear (deg) and U (V); one column per supply."""
    plt = pyplot()
    cols = [ideal] if limited is None else [ideal, limited]
    fig, axes = plt.subplots(3, len(cols), figsize=(6 * len(cols), 8), sharex=True, squeeze=False)
    for j, cmp in enumerate(cols):
        supply = "unlimited U" if cmp.supply_v is None else f"{cmp.supply_v:g} V supply"
        ax_t, ax_e, ax_u = axes[:, j]
        t = cmp.time_s
        ax_t.plot(t, np.degrees(cmp.linear_tilt_rad), "k-", lw=2.2, label="linear (eq. 5)")
        ax_t.plot(t, np.degrees(cmp.sim_tilt_rad), "C0--", lw=1.4, label=f"MuJoCo ({cmp.outcome})")
        err = np.degrees(cmp.sim_tilt_rad - cmp.linear_tilt_rad)
        ax_e.plot(
            t, err, "C3-", lw=1.0, label=f"vs continuous: NRMS {100 * cmp.nrms_continuous:.3g} %"
        )
        err_d = np.degrees(cmp.sim_tilt_rad - cmp.discrete_tilt_rad)
        ax_e.plot(t, err_d, "C2-", lw=1.0, label=f"vs discrete: NRMS {cmp.nrms_discrete:.2g}")
        ax_u.plot(t, cmp.linear_voltage_v, "k-", lw=2.2, label="linear")
        ax_u.plot(t, cmp.sim_voltage_v, "C0--", lw=1.4, label="MuJoCo (applied)")
        if cmp.supply_v is not None:
            for sign in (1, -1):
                ax_u.axhline(sign * cmp.supply_v, color="0.5", lw=0.8, ls=":")
        ax_t.set_title(supply)
        ax_t.set_ylabel("theta [deg]")
        ax_e.set_ylabel("MuJoCo - linear loop [deg]")
        ax_u.set_ylabel("U [V]")
        ax_u.set_xlabel("t [s]")
        for ax in (ax_t, ax_e, ax_u):
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(title or ideal.controller)
    fig.tight_layout()
    save_png(fig, path, dpi=100)


def capture_at(
    name: str,
    supply_v: float | None,
    anti_windup: str = DEFAULT_ANTI_WINDUP,
    current_limit_a: float | None = None,
) -> object:
    """The capture angle of a validation controller (by name; picklable for a process pool)."""
    return capture_angle(
        validation_controller(name),
        name=name,
        supply_v=supply_v,
        anti_windup=anti_windup,
        params=BikeParameters(),
        current_limit_a=current_limit_a,
    )
