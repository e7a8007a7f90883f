"""The capture angle: the largest initial tilt a controller brings back to ``balanced``.

Method (what ``sbtwb capture`` documents):

- **Experiment.** The bicycle starts at rest, tilted by theta0 > 0, the controller state at zero,
  w = 0; the ideal sensor (the controller sees the true tilt) or, with ``sensor="imu"``, the IMU
  and encoder models with :class:`SensorConfig`'s defaults (those of the shipped scenarios) and
  seed 0; the 1 kHz Tustin loop, the given anti-windup (default conditioning) and every other
  :class:`SimConfig` default, the given supply limit and driver current limit,
  ``duration_s`` (default 10 s) of simulated time. A start is *captured* when the outcome is
  ``balanced``: never past the 30 deg fall limit and inside the 0.1 deg band over the last
  0.5 s, and the flywheel not drifting (:mod:`sbtwb_sim.task.outcome`). A start that ends
  ``drifting`` is not captured: with ``sensor="imu"`` the gyro bias makes every tilt-only
  controller drift (the paper's controllers capture nothing there for that reason). The model
  is symmetric in theta (no payload, no wind), so only positive tilts are tried.
- **Bracket.** ``[0, fall_limit - resolution]`` = [0, 29.95] deg. 0 is captured by definition (the
  bike at rest upright stays there). The top is tried first: if it is captured, the capture angle
  is reported as "at least the top" (``top_captured``). The smallest start, one ``resolution``, is
  tried next: if it is not captured the controller captures nothing (angle 0).
- **Bisection** on the outcome to ``resolution`` (default 0.05 deg). The reported angle is the
  largest start found captured; the true boundary lies below it plus ``resolution``.
- **Monotonicity.** Bisection assumes the captured starts form one interval [0, angle]. It is
  checked afterwards: ``checks_below`` starts evenly spread in (0, angle) must all be captured and
  ``checks_above`` starts evenly spread between the first failure and the bracket top must all fail.
  Every exception is listed in ``violations`` (and ``monotonic`` is False).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import control

from . import loop
from .plant import BikeParameters
from .settings import DEFAULT_ANTI_WINDUP, SUPPLY_V, LoopSettings, SensorConfig
from .sim.config import SimConfig

__all__ = ["CaptureResult", "capture_angle", "capture_config"]


@dataclass
class CaptureResult:
    """The outcome of a capture-angle search.

    Attributes
    ----------
    controller : str
        Its name.
    supply_v : float or None
        Supply limit [V] (None: unlimited).
    anti_windup : str
        The loop's anti-windup scheme.
    sensor : str
        ``"ideal"`` or ``"imu"``.
    current_limit_a : float or None
        The driver's current limit [A] (None: none).
    capture_angle_deg : float
        The largest initial tilt found ``balanced`` [deg] (0 when even ``resolution_deg`` fails).
    first_failure_deg : float or None
        The smallest tried start above it that was not balanced [deg] (None if the top is captured).
    bracket_deg : tuple of float
        The search interval [deg].
    resolution_deg : float
        Bisection stops when the bracket is this narrow [deg].
    duration_s : float
        Simulated time of each trial [s].
    top_captured : bool
        The bracket's top itself is balanced: the capture angle is at least the top.
    monotonic : bool
        The checks below and above found no exception.
    violations : list of str
        The exceptions, one sentence each.
    trials : list of (float, str)
        Every start tried [deg] with its outcome, in order.
    """

    controller: str
    supply_v: float | None
    capture_angle_deg: float
    first_failure_deg: float | None
    bracket_deg: tuple[float, float]
    resolution_deg: float
    duration_s: float
    top_captured: bool
    monotonic: bool
    violations: list[str] = field(default_factory=list)
    trials: list[tuple[float, str]] = field(default_factory=list)
    anti_windup: str = DEFAULT_ANTI_WINDUP
    sensor: str = "ideal"
    current_limit_a: float | None = None


def capture_config(
    theta0_deg: float,
    supply_v: float | None,
    duration_s: float = 10.0,
    *,
    anti_windup: str = DEFAULT_ANTI_WINDUP,
    sensor: str = "ideal",
    current_limit_a: float | None = None,
) -> SimConfig:
    """The trial experiment: initial tilt ``theta0_deg`` [deg], defaults otherwise.

    ``sensor`` is ``"ideal"`` or ``"imu"`` (the IMU and encoder with SensorConfig's defaults);
    ``current_limit_a`` the driver's current limit [A] (None: none).
    """
    loop = LoopSettings(
        supply_v=supply_v,
        anti_windup=anti_windup,
        sensor=SensorConfig(model=sensor),  # type: ignore[arg-type]
        current_limit_a=current_limit_a,
    )
    return SimConfig(duration_s=duration_s, theta0_deg=theta0_deg, loop=loop)


def capture_angle(
    controller: control.StateSpace,
    *,
    name: str,
    supply_v: float | None = SUPPLY_V,
    params: BikeParameters | None = None,
    duration_s: float = 10.0,
    resolution_deg: float = 0.05,
    checks_below: int = 4,
    checks_above: int = 2,
    progress: Callable[[float, str], None] | None = None,
    simulate: Callable[..., object] | None = None,
    anti_windup: str = DEFAULT_ANTI_WINDUP,
    sensor: str = "ideal",
    current_limit_a: float | None = None,
) -> CaptureResult:
    """Find the capture angle by bisection (see the module docstring for the method).

    Parameters
    ----------
    controller : control.StateSpace
        Continuous-time controller, input e [rad], output U [V].
    name : str
        Its name (for the result and the runs).
    supply_v : float or None
        Supply limit [V]; None is the ideal actuator.
    params : BikeParameters, optional
        The bicycle (Table I by default).
    duration_s : float
        Simulated time of each trial [s].
    resolution_deg : float
        Width of the final bracket [deg].
    checks_below, checks_above : int
        Number of monotonicity checks inside and above the captured interval.
    progress : callable, optional
        Called after each trial with ``(theta0_deg, outcome)``.
    simulate : callable, optional
        Replaces :func:`sbtwb_sim.loop.simulate` (same signature), for tests.
    anti_windup : {"none", "conditioning", "back_calculation"}
        The loop's anti-windup scheme.
    sensor : {"ideal", "imu"}
        The sensor model of every trial.
    current_limit_a : float or None
        The motor driver's current limit [A]; None: none.

    Returns
    -------
    CaptureResult
    """
    base = capture_config(
        0.0,
        supply_v,
        duration_s,
        anti_windup=anti_windup,
        sensor=sensor,
        current_limit_a=current_limit_a,
    )
    top = base.fall_limit_deg - resolution_deg
    captured = _Trials(base, controller, name, params, progress, simulate or loop.simulate)
    angle, failure, top_ok, violations = _search(
        captured, top, resolution_deg, checks_below, checks_above
    )
    return CaptureResult(
        controller=name,
        supply_v=supply_v,
        capture_angle_deg=angle,
        first_failure_deg=failure,
        bracket_deg=(0.0, top),
        resolution_deg=resolution_deg,
        duration_s=duration_s,
        top_captured=top_ok,
        monotonic=not violations,
        violations=violations,
        trials=captured.trials,
        anti_windup=anti_windup,
        sensor=sensor,
        current_limit_a=current_limit_a,
    )


class _Trials:
    """``captured(theta0)``: one run from ``theta0`` [deg] (each start once), ends balanced?"""

    def __init__(
        self,
        base: SimConfig,
        controller: control.StateSpace,
        name: str,
        params: BikeParameters | None,
        progress: Callable[[float, str], None] | None,
        simulate: Callable[..., object],
    ) -> None:
        self._base = base
        self._controller = controller
        self._name = name
        self._params = params
        self._progress = progress
        self._simulate = simulate
        self.trials: list[tuple[float, str]] = []
        self._cache: dict[float, bool] = {}

    def __call__(self, theta0: float) -> bool:
        theta0 = round(theta0, 9)
        if theta0 in self._cache:
            return self._cache[theta0]
        result = self._simulate(
            replace(self._base, theta0_deg=theta0),
            self._controller,
            name=self._name,
            params=self._params,
        )
        outcome = result.outcome  # type: ignore[attr-defined]
        self.trials.append((theta0, outcome))
        if self._progress is not None:
            self._progress(theta0, outcome)
        self._cache[theta0] = outcome == "balanced"
        return self._cache[theta0]


def _search(
    captured: Callable[[float], bool],
    top: float,
    resolution_deg: float,
    checks_below: int,
    checks_above: int,
) -> tuple[float, float | None, bool, list[str]]:
    """The bracket, the bisection and the monotonicity checks of the module docstring.

    Returns the capture angle [deg], the first failure [deg] (None when the top is captured),
    whether the top is captured, and the monotonicity violations.
    """
    if captured(top):
        return top, None, True, _check(captured, 0.0, top, None, top, checks_below, 0)
    if not captured(resolution_deg):
        violations = _check(captured, 0.0, 0.0, resolution_deg, top, 0, checks_above)
        return 0.0, resolution_deg, False, violations
    lo, hi = resolution_deg, top
    while hi - lo > resolution_deg:
        mid = 0.5 * (lo + hi)
        if captured(mid):
            lo = mid
        else:
            hi = mid
    violations = _check(captured, 0.0, lo, hi, top, checks_below, checks_above)
    return lo, hi, False, violations


def _check(
    captured: Callable[[float], bool],
    start: float,
    angle: float,
    failure: float | None,
    top: float,
    below: int,
    above: int,
) -> list[str]:
    """Monotonicity: starts in (start, angle) must be captured, starts in (failure, top] not."""
    out = []
    for k in range(1, below + 1):
        theta0 = start + (angle - start) * k / (below + 1)
        if theta0 > 0 and not captured(theta0):
            out.append(f"{theta0:.3f} deg, below the capture angle, is not balanced")
    if failure is not None:
        for k in range(1, above + 1):
            theta0 = failure + (top - failure) * k / (above + 1)
            if not math.isclose(theta0, failure) and captured(theta0):
                out.append(f"{theta0:.3f} deg, above the first failure, is balanced")
    return out
