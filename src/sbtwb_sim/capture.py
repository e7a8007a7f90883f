"""The capture angle: the largest initial tilt a controller brings back to ``balanced``.

Method (what ``sbtwb capture`` documents):

- **Experiment.** The bicycle starts at rest, tilted by theta0, the controller state at zero,
  w = 0; the ideal sensor (the controller sees the true tilt) or, with ``sensor="imu"``, the IMU
  and encoder models with :class:`SensorConfig`'s defaults (those of the shipped scenarios) and
  seed 0; the 1 kHz Tustin loop, the given anti-windup (default conditioning) and every other
  :class:`SimConfig` default, the given supply limit and driver current limit,
  ``duration_s`` (default 10 s) of simulated time. A start is *captured* when the outcome is
  ``balanced``: never past the 30 deg fall limit and inside the 0.1 deg band over the last
  0.5 s, and the flywheel not drifting (:mod:`sbtwb_sim.task.outcome`). A start that ends
  ``drifting`` is not captured: with ``sensor="imu"`` the gyro bias makes every tilt-only
  controller drift (the paper's controllers capture nothing there for that reason).
- **Both signs.** The search below runs once for positive starts and once for negative ones
  (``signs="both"``, the default): ``positive_deg`` is the largest positive start found
  captured, ``negative_deg`` the negative start of largest magnitude found captured (a number
  <= 0), and the capture angle the smaller magnitude of the two. With the ideal sensor the loop
  is odd-symmetric in theta (no payload, no wind, a start from rest), so the two sides agree
  exactly; the IMU's gyro bias breaks the symmetry. ``signs="positive"`` searches the positive
  side only (``negative_deg`` None), for callers that rely on that symmetry.
- **Bracket** (each side, in magnitude). ``[0, fall_limit - resolution]`` = [0, 29.95] deg. 0
  is captured by definition (the bike at rest upright stays there). The top is tried first: if
  it is captured, the capture angle is reported as "at least the top" (``top_captured``). The
  smallest start, one ``resolution``, is tried next: if it is not captured the controller
  captures nothing (angle 0).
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
        The smaller magnitude of ``positive_deg`` and ``negative_deg`` [deg] (0 when even
        ``resolution_deg`` fails on a side).
    first_failure_deg : float or None
        On the side that sets the capture angle, the smallest magnitude tried above it that was
        not balanced [deg] (None if the top is captured on both sides).
    bracket_deg : tuple of float
        The search interval [deg].
    resolution_deg : float
        Bisection stops when the bracket is this narrow [deg].
    duration_s : float
        Simulated time of each trial [s].
    top_captured : bool
        The bracket's top itself is balanced on every side searched: the capture angle is at
        least the top.
    monotonic : bool
        The checks below and above found no exception on either side.
    violations : list of str
        The exceptions, one sentence each.
    trials : list of (float, str)
        Every start tried [deg] (signed) with its outcome, in order.
    positive_deg : float or None
        The largest positive start found ``balanced`` [deg].
    negative_deg : float or None
        The negative start of largest magnitude found ``balanced`` [deg] (<= 0; None when only
        the positive side was searched).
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
    positive_deg: float | None = None
    negative_deg: float | None = None


@dataclass(frozen=True)
class _Side:
    """One sign's search: the angle and first failure in magnitude [deg], top, violations."""

    angle: float
    failure: float | None
    top: bool
    violations: list[str]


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
    signs: str = "both",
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
    anti_windup, sensor : str
        The loop's anti-windup scheme (``"none"``, ``"conditioning"``, ``"back_calculation"``)
        and the sensor model of every trial (``"ideal"``, ``"imu"``).
    current_limit_a : float or None
        The motor driver's current limit [A]; None: none.
    signs : {"both", "positive"}
        Search both signs of the start, or the positive side only.

    Returns
    -------
    CaptureResult
    """
    if signs not in ("both", "positive"):
        raise ValueError(f"signs must be 'both' or 'positive', not {signs!r}")
    base = capture_config(
        0.0,
        supply_v,
        duration_s,
        anti_windup=anti_windup,
        sensor=sensor,
        current_limit_a=current_limit_a,
    )
    top = base.fall_limit_deg - resolution_deg
    trials = _Trials(base, controller, name, params, progress, simulate or loop.simulate)
    sides = {
        sign: _search(trials, sign, top, resolution_deg, checks_below, checks_above)
        for sign in ((1.0, -1.0) if signs == "both" else (1.0,))
    }
    result = CaptureResult(
        name, supply_v, 0.0, None, (0.0, top), resolution_deg, duration_s, False, True
    )
    result = replace(result, trials=trials.trials, anti_windup=anti_windup, sensor=sensor)
    return _with_sides(replace(result, current_limit_a=current_limit_a), sides)


def _with_sides(result: CaptureResult, sides: dict[float, _Side]) -> CaptureResult:
    """``result`` with the figures of the sides searched (+1.0, and -1.0 when both)."""
    limiting = min(sides.values(), key=lambda side: side.angle)
    negative = sides.get(-1.0)
    return replace(
        result,
        capture_angle_deg=limiting.angle,
        first_failure_deg=limiting.failure,
        top_captured=all(side.top for side in sides.values()),
        monotonic=not any(side.violations for side in sides.values()),
        violations=[v for side in sides.values() for v in side.violations],
        positive_deg=sides[1.0].angle,
        negative_deg=None if negative is None else (-negative.angle if negative.angle else 0.0),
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
    trials: Callable[[float], bool],
    sign: float,
    top: float,
    resolution_deg: float,
    checks_below: int,
    checks_above: int,
) -> _Side:
    """The bracket, the bisection and the monotonicity checks of the module docstring.

    ``trials(theta0)`` runs the signed start; this side's starts are ``sign`` times magnitudes in
    the bracket. Returns the capture angle and the first failure in magnitude [deg] (the latter
    None when the top is captured), whether the top is captured, and the violations.
    """

    def captured(magnitude: float) -> bool:
        return trials(sign * magnitude)

    def check(angle: float, failure: float | None, below: int, above: int) -> list[str]:
        return _check(captured, sign, angle, failure, top, below, above)

    if captured(top):
        return _Side(top, None, True, check(top, None, checks_below, 0))
    if not captured(resolution_deg):
        return _Side(0.0, resolution_deg, False, check(0.0, resolution_deg, 0, checks_above))
    lo, hi = resolution_deg, top
    while hi - lo > resolution_deg:
        mid = 0.5 * (lo + hi)
        if captured(mid):
            lo = mid
        else:
            hi = mid
    return _Side(lo, hi, False, check(lo, hi, checks_below, checks_above))


def _check(
    captured: Callable[[float], bool],
    sign: float,
    angle: float,
    failure: float | None,
    top: float,
    below: int,
    above: int,
) -> list[str]:
    """Monotonicity: magnitudes in (0, angle) must be captured, those in (failure, top] not."""
    out = []
    for k in range(1, below + 1):
        theta0 = angle * k / (below + 1)
        if theta0 > 0 and not captured(theta0):
            out.append(
                f"{sign * theta0:.3f} deg, below the capture angle (in magnitude), is not balanced"
            )
    if failure is not None:
        for k in range(1, above + 1):
            theta0 = failure + (top - failure) * k / (above + 1)
            if not math.isclose(theta0, failure) and captured(theta0):
                out.append(
                    f"{sign * theta0:.3f} deg, above the first failure (in magnitude), is balanced"
                )
    return out
