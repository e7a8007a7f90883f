"""Design specifications: the TOML files of ``designs/`` (format in ``designs/README.md``).

:func:`load_spec` reads a file into a :class:`DesignSpec`. Every problem is an
:class:`~sbtwb_sim.errors.InputError` naming the file, the key (dotted, e.g. ``lqg.mode_weight``)
and the value, so ``sbtwb design`` prints one line and exits with code 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import read_toml
from ..paths import designs_dir, resolve_named_file
from ..plant import PARAMETER_KEYS, BikeParameters, read_bike
from ..reduction import METHODS as REDUCTIONS
from ..schema import Reader, in_file, is_number
from ..settings import ANTI_WINDUP, SUPPLY_V, LoopSettings, check_supply
from .uncertainty import UncertaintySet, parse_uncertainty

__all__ = [
    "METHODS",
    "DesignSpec",
    "HinfWeights",
    "LqgWeights",
    "Robustness",
    "Targets",
    "Weight",
    "load_spec",
    "parse_spec",
]

METHODS = ("lqg", "hinf")
_STATE_SIGNALS = ("tilt", "tilt_rate", "wheel_speed")
_UNKNOWN = " (see designs/README.md)"
_DEFAULT_LOOP = LoopSettings()


@dataclass(frozen=True)
class Weight:
    """A low-order weighting filter ``W(s) = num(s) / den(s)`` (descending powers, order <= 2).

    Attributes
    ----------
    num, den : tuple of float
        Coefficients; ``deg num <= deg den <= 2`` (first and second order only: no high-order
        polynomial is ever formed).
    """

    num: tuple[float, ...]
    den: tuple[float, ...]


@dataclass(frozen=True)
class Targets:
    """What the design must reach (``[targets]``), all capture angles in degrees.

    Attributes
    ----------
    capture_deg : float
        Capture angle at the supply, ideal sensors.
    capture_imu_deg : float or None
        Capture angle at the supply with the IMU and encoder models (``--sensor imu``).
    capture_current_limit_deg : float or None
        Capture angle at the supply with the driver's current limit ``actuator.current_limit_a``.
    """

    capture_deg: float
    capture_imu_deg: float | None = None
    capture_current_limit_deg: float | None = None


@dataclass(frozen=True)
class Robustness:
    """The robustness checks (``[robustness]``): runs from ``tilt_deg`` that must balance.

    Attributes
    ----------
    tilt_deg : float
        Initial tilt of every check [deg].
    m1, h1, I1 : float
        Relative spreads: the 8 corners ``m1 (1 +- m1)``, ``h1 (1 +- h1)``, ``I1 (1 +- I1)``.
    payload_kg, payload_height_m, payload_add_s : float
        A point mass added to the frame at ``payload_height_m`` above the contact line at
        ``payload_add_s`` [kg, m, s] (no payload check when ``payload_kg`` is 0).
    duration_s : float
        Length of every check run [s].
    """

    tilt_deg: float = 1.0
    m1: float = 0.3
    h1: float = 0.2
    I1: float = 0.3
    payload_kg: float = 5.0
    payload_height_m: float = 0.3
    payload_add_s: float = 1.0
    duration_s: float = 10.0


@dataclass(frozen=True)
class LqgWeights:
    """The ``[lqg]`` table: LQR weights and the bounded search grid (``designs/README.md``).

    Attributes
    ----------
    control_weight : float
        R, the weight of U^2 [1/V^2].
    tilt_weight, tilt_rate_weight : float
        Diagonal weights of theta^2 [1/rad^2] and theta_dot^2 [s^2/rad^2].
    mode_weight : tuple of float
        Grid of q_z, the weight of the unstable mode's coordinate z^2 (z = w^T x, w its left
        eigenvector with w_theta = 1) [1/rad^2].
    wheel_speed_weight : tuple of float
        Grid of q_w, the weight of phi_dot^2 [s^2/rad^2].
    max_candidates : int
        The search tries at most this many grid points (in grid order).
    max_seconds : float
        ... and stops after this much wall time (the best so far is kept).
    resolution_deg : float
        Capture-angle resolution of the search's bisections [deg].
    process_noise_v : float
        Estimator only: standard deviation of the input (voltage) disturbance [V].
    measurement_noise : dict
        Estimator only: standard deviation of each measured signal (SI units).
    """

    control_weight: float = 1.0
    tilt_weight: float = 1.0
    tilt_rate_weight: float = 1.0
    mode_weight: tuple[float, ...] = (1e4, 1e6, 1e8)
    wheel_speed_weight: tuple[float, ...] = (1e-2, 1.0, 1e2)
    max_candidates: int = 9
    max_seconds: float = 900.0
    resolution_deg: float = 0.05
    process_noise_v: float = 1.0
    measurement_noise: dict[str, float] = field(
        default_factory=lambda: {"tilt": 1e-3, "tilt_rate": 2e-3, "wheel_speed": 3.0}
    )


@dataclass(frozen=True)
class HinfWeights:
    """The ``[hinf]`` table: mixed-sensitivity weights and the reduction.

    Attributes
    ----------
    sensitivity : Weight
        W1 on S = 1 / (1 + P K).
    effort : Weight
        W2 on K S (the voltage per unit of tilt disturbance) [1/V per rad].
    complementary : Weight or None
        W3 on T = P K / (1 + P K).
    gamma_factor : float
        The central controller is synthesised at ``gamma_factor`` times the optimal gamma
        (>= 1; SB10AD, suboptimal job), which keeps it well conditioned.
    reduced_order : int
        Order of the reduced controllers.
    reductions : tuple of str
        The reduction methods (``sbtwb_sim.reduction.reduce``), each written beside the full
        controller as ``STEM_METHOD.toml``.
    """

    sensitivity: Weight
    effort: Weight
    complementary: Weight | None = None
    gamma_factor: float = 1.2
    reduced_order: int = 4
    reductions: tuple[str, ...] = ("dpp", "balanced")


@dataclass(frozen=True)
class DesignSpec:
    """A parsed design specification.

    Attributes
    ----------
    path : Path or None
        The file it came from.
    name, description : str
        The controller's name and description.
    method : {"lqg", "hinf"}
    params : BikeParameters
        The design plant (Table I with the file's ``[plant]`` overrides).
    supply_v : float
        Supply limit [V].
    current_limit_a : float or None
        The driver's current limit at which ``targets.capture_current_limit_deg`` is checked [A].
    loop_rate_hz : float
        Loop rate [Hz] of the checks.
    anti_windup : str
        Anti-windup scheme of the checks.
    inputs : tuple of str
        The measured signals the controller takes.
    targets : Targets
    robustness : Robustness
    lqg : LqgWeights or None
    hinf : HinfWeights or None
    uncertainty : UncertaintySet or None
        The ``[uncertainty]`` table's box; None: the robust margin is taken over the box of
        ``[robustness]`` (:func:`sbtwb_sim.design.robust.from_robustness`).
    """

    path: Path | None
    name: str
    description: str
    method: str
    params: BikeParameters
    supply_v: float
    current_limit_a: float | None
    loop_rate_hz: float
    anti_windup: str
    inputs: tuple[str, ...]
    targets: Targets
    robustness: Robustness
    lqg: LqgWeights | None = None
    hinf: HinfWeights | None = None
    uncertainty: UncertaintySet | None = None


def _weight(r: Reader, name: str, required: bool) -> Weight | None:
    if not r.has(name):
        if required:
            raise r.error(name, "missing (a table with num and den)")
        r.used.add(name)
        return None
    t = r.sub(name)
    out = []
    for part in ("num", "den"):
        value = t.raw(part)
        ok = isinstance(value, list) and 1 <= len(value) <= 3
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        if not ok or not all(math.isfinite(v) for v in value):
            raise t.error(part, "must be a list of 1 to 3 finite numbers (order <= 2)", value)
        out.append(tuple(float(v) for v in value))
    t.done()
    num, den = out
    if den[0] == 0.0:
        raise t.error("den", "the leading coefficient must not be zero", list(den))
    if len(num) > len(den):
        raise t.error("num", "improper: deg num > deg den", list(num))
    return Weight(num, den)


def parse_spec(doc: dict[str, Any], file: str | None = None) -> DesignSpec:
    """A :class:`DesignSpec` from a parsed TOML document (see :func:`load_spec`)."""
    top = Reader(doc, file, "", _UNKNOWN)
    name = top.string("name", Path(file).stem if file else "designed")
    description = top.string("description", "")
    method = top.string("method", None, METHODS)
    if method is None:
        raise top.error("method", f"missing (one of {', '.join(METHODS)})")
    params = _plant(top)
    act = top.sub("actuator")
    supply = check_supply(act.raw("supply_v", SUPPLY_V), act.key("supply_v"), unlimited=False)
    current = act.number("current_limit_a", None)
    act.done()
    loop = top.sub("loop")
    rate = loop.number("rate_hz", _DEFAULT_LOOP.loop_rate_hz)
    anti_windup = loop.string("anti_windup", _DEFAULT_LOOP.anti_windup, ANTI_WINDUP)
    loop.done()
    inputs = _inputs(top.sub("sensors"), method)
    targets = _targets(top.sub("targets"), current)
    robustness = _robustness(top.sub("robustness"))
    uncertainty = None
    if top.has("uncertainty"):
        uncertainty = parse_uncertainty(top.raw("uncertainty"), file=file)
    lqg = hinf = None
    if method == "lqg":
        if "hinf" in doc:
            raise top.error("hinf", "a table of the other method (method = 'lqg')", doc["hinf"])
        lqg = _lqg(top.sub("lqg"))
    else:
        if "lqg" in doc:
            raise top.error("lqg", "a table of the other method (method = 'hinf')", doc["lqg"])
        hinf = _hinf(top.sub("hinf"))
    top.done()
    return DesignSpec(
        path=Path(file) if file else None,
        name=name,
        description=description,
        method=method,
        params=params,
        supply_v=supply,
        current_limit_a=current,
        loop_rate_hz=rate,
        anti_windup=anti_windup,
        inputs=inputs,
        targets=targets,
        robustness=robustness,
        lqg=lqg,
        hinf=hinf,
        uncertainty=uncertainty,
    )


def _plant(top: Reader) -> BikeParameters:
    """``[plant]``: Table I with the file's overrides (every parameter but the current limit)."""
    table = top.raw("plant", {})
    if not isinstance(table, dict):
        raise InputError("must be a table", file=top.file, key="plant", value=table)
    unknown = f"unknown parameter (known: {', '.join(sorted(PARAMETER_KEYS))})"
    params, _ = read_bike(table, file=top.file, where="plant", keys=PARAMETER_KEYS, unknown=unknown)
    return params


def _inputs(sensors: Reader, method: str) -> tuple[str, ...]:
    """``[sensors] inputs``: the measured signals the controller takes."""
    default_inputs = ["tilt", "tilt_rate", "wheel_speed"] if method == "lqg" else ["tilt_error"]
    inputs = sensors.raw("inputs", default_inputs)
    allowed = _STATE_SIGNALS if method == "lqg" else ("tilt_error",)
    ok = isinstance(inputs, list) and inputs and all(isinstance(v, str) for v in inputs)
    if not ok or any(v not in allowed for v in inputs) or len(set(inputs)) != len(inputs):
        raise sensors.error(
            "inputs",
            f"must be a non-empty list of distinct names from {', '.join(allowed)} "
            f"(method {method})",
            inputs,
        )
    if method == "lqg" and "tilt" not in inputs:
        raise sensors.error(
            "inputs",
            "must include 'tilt' (the tilt is not observable from the rates alone)",
            inputs,
        )
    sensors.done()
    return tuple(inputs)


def _targets(tg: Reader, current_limit_a: float | None) -> Targets:
    """``[targets]``; the current-limited target needs ``actuator.current_limit_a``."""
    targets = Targets(
        capture_deg=tg.number("capture_deg", 1.0),
        capture_imu_deg=tg.number("capture_imu_deg", None),
        capture_current_limit_deg=tg.number("capture_current_limit_deg", None),
    )
    tg.done()
    if targets.capture_current_limit_deg is not None and current_limit_a is None:
        raise InputError(
            "needs actuator.current_limit_a",
            file=tg.file,
            key="targets.capture_current_limit_deg",
            value=targets.capture_current_limit_deg,
        )
    return targets


def _robustness(rb: Reader) -> Robustness:
    """``[robustness]``: the spreads and the payload of the robustness runs."""
    d = Robustness()
    robustness = Robustness(
        tilt_deg=rb.number("tilt_deg", d.tilt_deg),
        m1=rb.number("m1", d.m1, positive=False),
        h1=rb.number("h1", d.h1, positive=False),
        I1=rb.number("I1", d.I1, positive=False),
        payload_kg=rb.number("payload_kg", d.payload_kg, positive=False),
        payload_height_m=rb.number("payload_height_m", d.payload_height_m, positive=False),
        payload_add_s=rb.number("payload_add_s", d.payload_add_s, positive=False),
        duration_s=rb.number("duration_s", d.duration_s),
    )
    for key in ("m1", "h1", "I1"):
        v = getattr(robustness, key)
        if not 0.0 <= v < 1.0:
            raise rb.error(key, "must be a relative spread in [0, 1)", v)
    for key in ("payload_kg", "payload_height_m", "payload_add_s"):
        if getattr(robustness, key) < 0:
            raise rb.error(key, "must not be negative", getattr(robustness, key))
    rb.done()
    return robustness


def _measurement_noise(t: Reader, default: dict[str, float]) -> dict[str, float]:
    """``lqg.measurement_noise``: ``{signal = std}`` over the defaults."""
    noise = t.raw("measurement_noise", dict(default))
    if not isinstance(noise, dict):
        raise t.error("measurement_noise", "must be a table {signal = std}", noise)
    mn = dict(default)
    for k, v in noise.items():
        if k not in _STATE_SIGNALS:
            raise t.error(f"measurement_noise.{k}", "unknown signal", v)
        if not is_number(v) or not (math.isfinite(v) and v > 0):
            raise t.error(f"measurement_noise.{k}", "must be finite and positive", v)
        mn[k] = float(v)
    return mn


def _lqg(t: Reader) -> LqgWeights:
    """``[lqg]``: the weights and the search of an LQG design."""
    dl = LqgWeights()
    mn = _measurement_noise(t, dl.measurement_noise)
    lqg = LqgWeights(
        control_weight=t.number("control_weight", dl.control_weight),
        tilt_weight=t.number("tilt_weight", dl.tilt_weight, positive=False),
        tilt_rate_weight=t.number("tilt_rate_weight", dl.tilt_rate_weight, positive=False),
        mode_weight=t.numbers("mode_weight", dl.mode_weight),
        wheel_speed_weight=t.numbers("wheel_speed_weight", dl.wheel_speed_weight),
        max_candidates=t.integer("max_candidates", dl.max_candidates),
        max_seconds=t.number("max_seconds", dl.max_seconds),
        resolution_deg=t.number("resolution_deg", dl.resolution_deg),
        process_noise_v=t.number("process_noise_v", dl.process_noise_v),
        measurement_noise=mn,
    )
    for key in ("tilt_weight", "tilt_rate_weight"):
        if getattr(lqg, key) < 0:
            raise t.error(key, "must not be negative", getattr(lqg, key))
    t.done()
    return lqg


def _hinf(t: Reader) -> HinfWeights:
    """``[hinf]``: the weights, the suboptimality and the reductions of an H-infinity design."""
    reductions = t.raw("reductions", ["dpp", "balanced"])
    ok = isinstance(reductions, list) and all(isinstance(m, str) for m in reductions)
    if not ok or any(m not in REDUCTIONS for m in reductions):
        raise t.error(
            "reductions", f"must be a list of names from {', '.join(REDUCTIONS)}", reductions
        )
    hinf = HinfWeights(
        sensitivity=_weight(t, "sensitivity", True),  # type: ignore[arg-type]
        effort=_weight(t, "effort", True),  # type: ignore[arg-type]
        complementary=_weight(t, "complementary", False),
        gamma_factor=t.number("gamma_factor", 1.2),
        reduced_order=t.integer("reduced_order", 4),
        reductions=tuple(reductions),
    )
    if hinf.gamma_factor < 1.0:
        raise t.error("gamma_factor", "must be at least 1 (1 = the optimum)", hinf.gamma_factor)
    t.done()
    return hinf


def load_spec(path: str | Path) -> DesignSpec:
    """Read a design specification by name (``designs/NAME.toml``) or by path.

    Format: ``designs/README.md``.

    Raises
    ------
    InputError
        Missing file, invalid TOML, unknown key, bad value: one line naming file, key and value.
    """
    path = resolve_named_file(path, designs_dir(), "design")
    file = str(path)
    _, doc = read_toml(path, "a design file")
    try:
        return parse_spec(doc, file)
    except InputError as exc:
        if exc.file is None:
            raise in_file(exc, file) from None
        raise
