"""The fit on ``mujoco.sysid`` and what the log can determine.

Parameters are :class:`mujoco.sysid.Parameter` objects with bounds in a ``ParameterDict``; the
optimiser's variables are the combinations of eq. (5) (:mod:`~sbtwb_sim.ident.variables`), the
solver Levenberg-Marquardt with the window states eliminated (:mod:`~sbtwb_sim.ident.solver`) on
the multiple-shooting residual of :class:`~sbtwb_sim.ident.model.Problem` (``mujoco.sysid``'s
own optimiser differentiates every window state separately); the 95 % intervals are
:func:`mujoco.sysid.calculate_intervals` of the parameters' Jacobian with the states
marginalised.

Rounds: (1) on windows a third as long (closer to linear far from the optimum), the window
states from the readings and two Gauss-Newton steps at the prior, a fit with the sensor delay
held; (2) the states carried to the full windows, the delay's best whole number of samples,
each channel's noise level, and a fit again with the delay free within half a sample; then the
intervals.

**What a log determines** (eq. (5) with friction, ``J = A - I2``): the motion depends on the
parameters only through ``B g / J`` (``A21``), ``a K / (R J)`` (``-B2``), ``a^2 K^2 / (R J)``
(``A23``), ``A / I2``, ``b_v / J`` and ``tau_c / J``: multiplying every inertia, torque constant
and friction by one factor changes nothing the voltage, the IMU and the encoder see. So ``a K =
A23 / B2`` is determined, but without the current only the products ``R J``, ``R B``, ``R I2``,
``R b_v``, ``R tau_c``: the fit then holds R at the prior and the inertias it reports are those
products divided by the prior's R. Viscous friction ``b_v phi_dot`` and the back-EMF torque
``a^2 K^2 phi_dot / R`` are both proportional to ``phi_dot``: without the current only their sum
shows (``A23`` is ``(a^2 K^2 / R + b_v) / J``), so the fit holds ``b_v`` at the prior too.
With the current ``i = (U - a K phi_dot) / R``, R and ``a K`` are determined, and so every
parameter (``b_v`` apart from the back-EMF).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

from ..errors import InputError
from ..plant import BikeParameters
from .logfile import Log
from .model import (
    DYNAMIC,
    MAX_DELAY_S,
    NAMES,
    SCALES,
    Problem,
    realise,
    state_bases,
    without_states,
)
from .solver import Solution, solve
from .variables import from_physical, to_physical

__all__ = ["COMBINATIONS", "Identification", "combinations", "identify", "whiteness"]

COMBINATIONS: dict[str, str] = {
    "A21_1_s2": "B g / J, the gravity term of eq. (5) [1/s^2]",
    "B2_rad_s2_v": "a K / (R J), the drive per volt [rad/s^2/V]",
    "A23_1_s": "(a^2 K^2 / R + b_v) / J, the back-EMF (and viscous friction) term [1/s]",
    "inertia_ratio": "A / I2, inertia about the contact line over the flywheel's [-]",
    "aK_v_s_rad": "a K, the motor constant through the gear [V s/rad] (with b_v held)",
    "b_v_over_J_1_s": "b_v / J, viscous friction [1/s]",
    "tau_c_over_J_rad_s2": "tau_c / J, Coulomb friction [rad/s^2]",
}
"""The combinations every log determines (module docstring)."""

CURRENT_FLOOR_A = 0.05
"""The smallest noise level the fit gives the current channel [A] (a current sensor's
resolution; a simulated log's current has no noise at all)."""

FRICTION_STEP = 0.05
"""The finite-difference step of the friction variables (their units: 0.01 N m or 0.001 N m
s/rad over the prior's J): a secant across the small kinks of the cost where a window's
flywheel sticks or slips at another instant, not the slope within one such pattern."""

ROUND_ITERATIONS = (12, 8)
"""The optimiser's iterations at most in round 1 and in each later round."""

ROUND_TOLERANCE = (1e-4, 1e-6)
"""The fraction of the cost below which a step's decrease ends round 1 (a starting point for
the full windows) and each later round (about 0.1 on a cost of one per residual)."""

_WHITENESS_LAGS = 20
_WHITENESS_P = 0.001


def combinations(values: dict[str, float], g: float, a: float) -> dict[str, float]:
    """The identifiable combinations (:data:`COMBINATIONS`) of the physical values [SI]."""
    v = from_physical(values, g, a)
    return {
        "A21_1_s2": v["A21"],
        "B2_rad_s2_v": v["B2"],
        "A23_1_s": v["A23"],
        "inertia_ratio": values["A"] / values["I2"],
        "aK_v_s_rad": a * values["K"],
        "b_v_over_J_1_s": v["b_v_J"],
        "tau_c_over_J_rad_s2": v["tau_c_J"],
    }


def whiteness(
    residual: np.ndarray, basis: np.ndarray | None = None, lags: int = _WHITENESS_LAGS
) -> tuple[float, float]:
    """Box-Pierce statistic and its p-value of weighted residuals (windows x samples), the
    autocorrelation pooled over the windows.

    Projecting out each window's states correlates white noise a little (``E[r r^T] = I - U
    U^T``); with the projection's ``basis`` U (windows x samples x 3) that expected part is
    removed from each lag's sum before the test.
    """
    r = residual
    s0 = float(np.sum(r * r))
    e0 = r.size - (float(np.sum(basis * basis)) if basis is not None else 0.0)
    level = s0 / e0
    rho = np.empty(lags)
    for k in range(1, lags + 1):
        sk = float(np.sum(r[:, k:] * r[:, :-k]))
        ek = -float(np.sum(basis[:, k:, :] * basis[:, :-k, :])) if basis is not None else 0.0
        rho[k - 1] = (sk - level * ek) / s0
    q = float(r.size * np.sum(rho**2))
    return q, float(stats.chi2.sf(q, lags))


@dataclass
class Identification:
    """The result of :func:`identify` (SI units throughout).

    Attributes
    ----------
    bike : BikeParameters
        The identified bicycle (the project's parameter format).
    values, intervals : dict
        Every fitted parameter's value and 95 % half-width (``inf`` when the log does not
        determine it; absent for a parameter held fixed).
    fixed : list of str
        The parameters held at the prior (R without the current; the delay when asked).
    combos, combo_intervals : dict
        The identifiable combinations and their 95 % half-widths.
    correlation : ndarray
        The fitted parameters' correlation matrix (order of ``free``).
    free : list of str
        The fitted parameters, in order.
    whiteness : dict
        Per channel: ``{"q": Box-Pierce statistic, "p": p-value, "white": bool}``.
    sigma : dict
        Each channel's residual level (the noise the fit found).
    covariance : ndarray
        The covariance of the optimiser's variables (SI value = variable x ``SCALES`` or x
        ``scale``, the prior's value).
    windows, window_s, seconds : int, float, float
        Windows used, their length [s], wall time of the fit [s].
    cpu_seconds : float
        The fit's processor time [s] (the wall time on a shared machine is longer).
    """

    bike: BikeParameters
    values: dict[str, float]
    intervals: dict[str, float]
    fixed: list[str]
    combos: dict[str, float]
    combo_intervals: dict[str, float]
    correlation: np.ndarray
    free: list[str]
    whiteness: dict[str, dict[str, Any]]
    sigma: dict[str, float]
    windows: int
    window_s: float
    seconds: float
    cpu_seconds: float = 0.0
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    scale: dict[str, float] = field(default_factory=dict)
    residuals: dict[str, np.ndarray] = field(default_factory=dict)
    problem: Problem | None = None

    @property
    def fits(self) -> bool:
        """Whether every whiteness test passed (the model explains the log)."""
        return all(w["white"] for w in self.whiteness.values())


def _prior_values(prior: BikeParameters) -> dict[str, float]:
    return {
        "B": prior.gravity_moment,
        "A": prior.total_inertia,
        "I2": prior.I2,
        "K": math.sqrt(prior.Km * prior.Ke),
        "R": prior.R,
        "b_v": prior.b_v,
        "tau_c": prior.tau_c,
        "gyro_bias": 0.0,
        "accel_bias_y": 0.0,
        "accel_bias_z": 0.0,
        "delay": 0.0,
    }


_MEASUREMENT_BOUNDS = {
    "gyro_bias": (-50.0, 50.0),
    "accel_bias_y": (-100.0, 100.0),
    "accel_bias_z": (-100.0, 100.0),
    "delay": (0.0, MAX_DELAY_S / SCALES["delay"]),
}


def _variable_scales(prior: dict[str, float], g: float, a: float) -> dict[str, float]:
    """SI value per unit of each optimiser variable: the prior's value for the ratios, a
    friction of 0.01 N m or 0.001 N m s/rad over the prior's J for the friction terms, and
    ``model.SCALES`` for the sensors."""
    base = from_physical(prior, g, a)
    j = prior["A"] - prior["I2"]
    scales = {k: base[k] for k in ("A21", "B2", "A23", "J_over_I2", "R")}
    scales.update(tau_c_J=1e-2 / j, b_v_J=1e-3 / j)
    scales.update({k: SCALES[k] for k in _MEASUREMENT_BOUNDS})
    return scales


def _bounds(name: str, start: float) -> tuple[float, float, float]:
    """Start, lower and upper bound of an optimiser variable in its units: the ratios within
    0.3 to 3 times the prior, the friction terms from 0 (started off the bound, sysid's
    advice)."""
    if name in _MEASUREMENT_BOUNDS:
        return (start, *_MEASUREMENT_BOUNDS[name])
    if name in ("tau_c_J", "b_v_J"):
        hi = 50.0 if name == "tau_c_J" else 100.0
        return max(start, 0.02 * hi), 0.0, hi
    return start, 0.3, 3.0


def _forward_differences(f: Any, x: np.ndarray, relative: float) -> tuple[np.ndarray, np.ndarray]:
    """``f(x)`` and its forward-difference Jacobian, each step ``relative x max(|x_j|, 1)``."""
    base = np.asarray(f(x), dtype=float)
    out = np.zeros((base.size, x.size))
    for j in range(x.size):
        step = relative * max(abs(x[j]), 1.0)
        xs = x.copy()
        xs[j] += step
        out[:, j] = (np.asarray(f(xs), dtype=float) - base) / step
    return base, out


class _Fit:
    """One round's optimiser view: variables <-> SI values, and the residual function.

    The optimiser's variables are :mod:`~sbtwb_sim.ident.variables`' combinations and the
    sensors'; ``free`` names the physical parameters they determine (as many). ``base`` holds
    every parameter's current SI value (the fixed ones stay there); ``delay`` the sensor
    delay's bounds [s] when it is free this round.
    """

    def __init__(
        self,
        problem: Problem,
        prior: BikeParameters,
        base: dict[str, float],
        fixed: set[str],
        delay: tuple[float, float] | None,
    ) -> None:
        from mujoco import sysid

        self.problem, self.prior = problem, prior
        self.base, self.prior_values = dict(base), _prior_values(prior)
        self.free = [n for n in NAMES if n not in fixed and (n != "delay" or delay is not None)]
        sensors = [n for n in self.free if n not in DYNAMIC]
        dynamic = ["A21", "B2", "A23", "J_over_I2", "tau_c_J"]
        dynamic += [v for v, n in (("R", "R"), ("b_v_J", "b_v")) if n in self.free]
        self.variables = dynamic + sensors
        self.friction = np.array([v in ("tau_c_J", "b_v_J") for v in self.variables])
        self.held_b_v = None if "b_v" in self.free else self.base["b_v"]
        self.scales = _variable_scales(self.prior_values, prior.g, prior.a)
        self.variable_base = from_physical(self.base, prior.g, prior.a)
        self.variable_base.update({k: self.base[k] for k in sensors})
        params = sysid.ParameterDict()
        for name in self.variables:
            start, lo, hi = _bounds(name, self.variable_base[name] / self.scales[name])
            if name == "delay" and delay is not None:
                lo, hi = delay[0] / SCALES[name], delay[1] / SCALES[name]
                start = min(max(start, lo + 0.05 * (hi - lo)), hi - 0.05 * (hi - lo))
            params.add(sysid.Parameter(name, start, lo, hi))
        self.params = params
        self.progress: Any = None  # called with (iteration, cost) by the solver

    def values(self, x: np.ndarray) -> dict[str, float]:
        """SI values of every parameter at the variables ``x`` (the others at ``base``)."""
        v = dict(self.variable_base)
        for name, xi in zip(self.variables, x, strict=True):
            v[name] = float(xi) * self.scales[name]
        out = dict(self.base)
        out.update(to_physical(v, self.prior.g, self.prior.a, self.held_b_v))
        out.update({k: v[k] for k in self.variables if k in self.base})
        return out

    def physical_jacobian(self, x: np.ndarray) -> np.ndarray:
        """d(free physical parameter / its scale) / d(variable) at ``x``, forward
        differences (the covariance's map to the physical parameters)."""

        def scaled(xs: np.ndarray) -> np.ndarray:
            values = self.values(xs)
            return np.array([values[n] / SCALES.get(n, self.prior_values[n]) for n in self.free])

        return _forward_differences(scaled, x, 1e-7)[1]

    def split(self, values: dict[str, float]) -> tuple[BikeParameters, dict[str, float]]:
        extra = {k: values[k] for k in NAMES if k not in DYNAMIC}
        return realise(self.prior, values), extra

    def residual(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The weighted residual (windows x residuals) at the variables ``x`` and the window
        states ``z``."""
        bike, extra = self.split(self.values(x))
        return self.problem.raw_residual(bike, z, extra)

    def jacobian(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, ...]:
        """The residual and its forward-difference Jacobians in the variables and the window
        states, every rollout in one batched call."""
        problem = self.problem
        bike, extra = self.split(self.values(x))
        steps = 1e-6 * np.maximum(np.abs(x), 1.0)
        steps[self.friction] = FRICTION_STEP  # a secant across the friction's stick-slip kinks
        moved = []
        for j in range(x.size):
            xj = x.copy()
            xj[j] += steps[j]
            moved.append(self.split(self.values(xj)))
        states = [(bike, m) for m in problem.moved_states(z)]
        problem.prefetch([(bike, z), *states] + [(b, z) for b, _ in moved])  # one rollout call
        jz = problem.state_jacobian(bike, extra, z)
        r0 = problem.raw_residual(bike, z, extra)
        jp = np.stack(
            [
                (problem.raw_residual(b, z, e) - r0) / h
                for (b, e), h in zip(moved, steps, strict=True)
            ],
            axis=2,
        )
        return r0, jp, jz

    def run(self, iterations: int, tolerance: float) -> tuple[np.ndarray, Solution]:
        """The fit from the current variables and the problem's window states, which move to
        the optimum's."""
        lo, hi = self.params.get_bounds()
        sol = solve(
            self.residual,
            self.jacobian,
            self.params.as_vector(),
            self.problem.z0,
            (lo, hi),
            iterations,
            tolerance,
            progress=self.progress,
        )
        self.params.update_from_vector(sol.p)
        self.problem.z0, self.problem.jz = sol.z, sol.jz
        return sol.p, sol


def _progress(message: str, quiet: bool) -> None:
    if not quiet:
        print(f"identify: {message}", file=sys.stderr, flush=True)


def _iteration_progress(round_: int, quiet: bool, t0: float) -> Any:
    def report(iteration: int, cost: float) -> None:
        elapsed = time.perf_counter() - t0
        _progress(
            f"round {round_}, iteration {iteration}: cost {cost:.6g} ({elapsed:.1f} s)", quiet
        )

    return report


def _scan_delay(problem: Problem, prior: BikeParameters, values: dict[str, float]) -> float:
    """The whole number of samples of sensor delay that fits best at these values [s].

    A pure delay of a reading under a held voltage jumps where the delayed instant crosses a
    sample (the accelerometer sees the voltage's step), so the residual is smooth in the delay
    only within half a sample of a whole number: the fit looks for the best whole number first
    (no new rollout: the delay acts on the readings only) and then refines it within +-half a
    sample.
    """
    bike = realise(prior, values)
    period = problem.period
    costs = []
    for k in range(int(MAX_DELAY_S / period) + 1):
        extra = {n: values[n] for n in NAMES if n not in DYNAMIC}
        extra["delay"] = k * period
        costs.append(problem.projected_cost(bike, extra))
    return int(np.argmin(costs)) * period


def _levels(problem: Problem, prior: BikeParameters, values: dict[str, float]) -> None:
    """Each channel's noise level from its residuals at ``values`` (the window states there)."""
    bike = realise(prior, values)
    extra = {k: values[k] for k in NAMES if k not in DYNAMIC}
    for name, r in problem.channel_residuals(bike, extra).items():
        if name == "encoder":
            r = r * problem.encoder_weight
        floor = CURRENT_FLOOR_A if name == "current" else 1e-9
        problem.sigma[name] = max(float(np.sqrt(np.mean(r * r))), floor)


def _rounds(
    problem: Problem,
    prior: BikeParameters,
    fixed: dict[str, float],
    quiet: bool,
    t0: float,
    rounds: int = 2,
) -> tuple[_Fit, np.ndarray, Solution]:
    """Round 1 on windows a third as long, with the delay held; the window states carried
    over to the full windows; the delay's whole samples; round 2 with the noise levels and the
    delay's interval at round 1's estimate (module docstring); each further round the fit again
    from the last estimate."""
    values = _prior_values(prior)
    values.update(fixed)
    short = Problem(problem.log, prior, problem.window_s / 3, problem.sigma)
    fit = _Fit(short, prior, values, set(fixed) | {"delay"}, None)
    fit.progress = _iteration_progress(1, quiet, t0)
    short.recentre(*fit.split(values))
    x, result = fit.run(ROUND_ITERATIONS[0], ROUND_TOLERANCE[0])
    values = fit.values(x)
    _progress(f"round 1: cost {result.cost:.6g} ({time.perf_counter() - t0:.1f} s)", quiet)
    at = np.searchsorted(short.windows.starts, problem.windows.starts)
    problem.z0 = short.z0[np.minimum(at, short.size - 1)]
    problem.recentre(*fit.split(values), steps=1)
    delay = None
    if "delay" not in fixed:
        values["delay"] = _scan_delay(problem, prior, values)
        half = 0.49 * problem.period
        delay = (max(values["delay"] - half, 0.0), values["delay"] + half)
    _levels(problem, prior, values)
    for i in range(1, rounds):
        fit = _Fit(problem, prior, values, set(fixed), delay)
        fit.progress = _iteration_progress(i + 1, quiet, t0)
        x, result = fit.run(ROUND_ITERATIONS[1], ROUND_TOLERANCE[1])
        values = fit.values(x)
        cost = result.cost
        _progress(f"round {i + 1}: cost {cost:.6g} ({time.perf_counter() - t0:.1f} s)", quiet)
    return fit, x, result


def _intervals(fit: _Fit, sol: Solution) -> tuple[np.ndarray, np.ndarray]:
    """The covariance and 95 % half-widths of the parameters with the window states
    marginalised: ``sysid.calculate_intervals`` of the parameters' Jacobian with what each
    window's states explain projected out."""
    from mujoco import sysid

    projected = without_states(state_bases(sol.jz), sol.jp)
    n, width, p = sol.jp.shape
    return sysid.calculate_intervals([sol.r.ravel()], projected.reshape(n * width, p))


def _to_si(fit: _Fit, name: str, value: float) -> float:
    return value * SCALES.get(name, fit.prior_values[name])


def _combo_intervals(
    fit: _Fit, x: np.ndarray, cov: np.ndarray
) -> tuple[dict[str, float], dict[str, float]]:
    """The combinations and their half-widths by the delta method on ``cov``."""
    g, a = fit.prior.g, fit.prior.a
    base = combinations(fit.values(x), g, a)

    def combos(xs: np.ndarray) -> np.ndarray:
        moved = combinations(fit.values(xs), g, a)
        return np.array([moved[k] for k in base])

    grads = _forward_differences(combos, x, 1e-6)[1]
    t = float(stats.norm.ppf(0.975))
    var = np.einsum("ij,jk,ik->i", grads, cov, grads)
    half = {k: t * math.sqrt(max(v, 0.0)) for k, v in zip(base, var, strict=True)}
    return base, half


def check_log_for_fit(log: Log, window_s: float) -> None:
    """A log the fit can use: a uniform sample period, at least one window.

    Raises
    ------
    InputError
        Naming the log, the ``time`` column and the row (as :func:`~.logfile.read_log` names
        rows).
    """
    t = log.time_s
    step = np.diff(t)
    period = float(np.median(step))
    bad = np.flatnonzero(np.abs(step - period) > 0.05 * period)
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(
            f"the sample period changes (median {period:g} s, here {step[bad[0]]:g} s)",
            file=log.path,
            key=f"time (row {log.first_row + i})",
            value=float(t[i]),
        )
    if t[-1] - t[0] <= window_s:
        raise InputError(
            f"the log is shorter than one window ({window_s:g} s)",
            file=log.path,
            key=f"time (row {log.first_row + t.size - 1})",
            value=float(t[-1]),
        )


def identify(
    log: Log,
    prior: BikeParameters,
    *,
    window_s: float = 0.3,
    delay_s: float | None = None,
    rounds: int = 2,
    quiet: bool = False,
) -> Identification:
    """Identify the bicycle and the sensors of a log (module docstring).

    Parameters
    ----------
    log : Log
        The run's log.
    prior : BikeParameters
        The starting point; its masses, heights ``h2``, gear and gravity are kept, and its R
        when the log has no current.
    window_s : float
        Length of the shooting windows [s].
    delay_s : float or None
        Hold the sensor delay at this value [s]; None fits it.
    rounds : int
        Rounds of the fit (at least 2; module docstring).
    quiet : bool
        No progress on stderr.
    """
    t0, cpu0 = time.perf_counter(), time.process_time()
    sigma = {"gyro": 1.5e-3, "accel_y": 0.04, "accel_z": 0.04, "current": 0.05}
    sigma["encoder"] = 2 * math.pi / log.encoder_ppr / 12**0.5
    check_log_for_fit(log, window_s)
    problem = Problem(log, prior, window_s, sigma)
    fixed: dict[str, float] = {}
    if log.current_a is None:
        fixed["R"] = prior.R
        fixed["b_v"] = prior.b_v  # indistinguishable from the back-EMF (module docstring)
    if delay_s is not None:
        fixed["delay"] = float(delay_s)
    _progress(f"{problem.size} windows of {window_s:g} s", quiet)
    fit, x, result = _rounds(problem, prior, fixed, quiet, t0, max(2, rounds))
    cov_variables, _ = _intervals(fit, result)
    values = fit.values(x)
    to_free = fit.physical_jacobian(x)
    cov = to_free @ cov_variables @ to_free.T
    half = float(stats.norm.ppf(0.975)) * np.sqrt(np.maximum(np.diag(cov), 0.0))
    intervals = {n: abs(_to_si(fit, n, h)) for n, h in zip(fit.free, half, strict=True)}
    sd = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    corr = cov / np.outer(sd, sd)
    combos, combo_half = _combo_intervals(fit, x, cov_variables)
    bike, extra = fit.split(values)
    res = problem.channel_residuals(bike, extra)
    white = {}
    for name in ("gyro", "accel_y"):
        q, p = whiteness(res[name] / problem.sigma[name], problem.projected_basis(name))
        white[name] = {"q": q, "p": p, "white": bool(p >= _WHITENESS_P)}
    return Identification(
        bike=bike,
        values=values,
        intervals=intervals,
        fixed=sorted(fixed),
        combos=combos,
        combo_intervals=combo_half,
        correlation=corr,
        free=list(fit.free),
        whiteness=white,
        sigma=dict(problem.sigma),
        windows=problem.size,
        window_s=window_s,
        seconds=time.perf_counter() - t0,
        cpu_seconds=time.process_time() - cpu0,
        covariance=cov,
        scale=dict(fit.prior_values),
        residuals=res,
        problem=problem,
    )
