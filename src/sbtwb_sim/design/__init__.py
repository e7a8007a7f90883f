"""Designing balance controllers for the real bicycle: ``sbtwb design SPEC.toml --out PATH``.

- :mod:`.spec` -- the design files of ``designs/`` (format: ``designs/README.md``).
- :mod:`.bounds` -- the physical bounds on the capture angle (static, back-EMF, current limit).
- :mod:`.lqg` -- state feedback on (theta, theta_dot, phi_dot), weights by a bounded search.
- :mod:`.hinf` -- the paper's structure (theta only) by mixed-sensitivity H-infinity synthesis,
  then reduced.
- :mod:`.evaluate` -- capture angles and robustness runs against a spec's targets.
- :mod:`.uncertainty`, :mod:`.robust` -- an uncertainty set (parameter intervals) and the robust
  margin over it: the smallest damping ratio over its corners, the largest payload kept.
- :mod:`.table` -- the table of every controller (``sbtwb validate``, the README).

:func:`design` runs a spec and returns the controllers it produces and a report;
:func:`write_controllers` writes them as controller files (``controllers/README.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..analysis import margins
from ..controllers import save
from ..plant import linear_plant
from .bounds import (
    current_limit_bound_deg,
    linear_capture_bound_deg,
    static_bound_deg,
    unstable_mode,
)
from .evaluate import check_targets, closed_loop_poles, is_stable, robust_cases
from .hinf import hinf_design, peak_voltage_per_deg
from .lqg import search
from .robust import robust_margin, uncertainty_set
from .spec import DesignSpec, load_spec

__all__ = [
    "DesignResult",
    "current_limit_bound_deg",
    "design",
    "linear_capture_bound_deg",
    "load_spec",
    "static_bound_deg",
    "uncertainty_set",
    "unstable_mode",
    "write_controllers",
]


@dataclass
class DesignResult:
    """What a design produced.

    Attributes
    ----------
    spec : DesignSpec
    controllers : list of (suffix, control.StateSpace, description)
        The main controller has suffix ``""``; reductions ``"_dpp"``, ``"_balanced"``, ...
    report : dict
        JSON-friendly: the bounds, the method's figures, each controller's linear checks.
    """

    spec: DesignSpec
    controllers: list[tuple[str, control.StateSpace, str]] = field(default_factory=list)
    report: dict[str, Any] = field(default_factory=dict)


def _bounds(spec: DesignSpec) -> dict[str, float]:
    out = {
        "static_bound_deg": static_bound_deg(spec.params, spec.supply_v),
        "linear_capture_bound_deg": linear_capture_bound_deg(spec.params, spec.supply_v),
    }
    if spec.current_limit_a is not None:
        out["current_limit_bound_deg"] = current_limit_bound_deg(spec.params, spec.current_limit_a)
    return out


def _linear_checks(spec: DesignSpec, ctrl: control.StateSpace) -> dict[str, Any]:
    info: dict[str, Any] = {
        "order": ctrl.nstates,
        "inputs": list(ctrl.input_labels),
        "controller_poles": np.linalg.eigvals(ctrl.A).tolist() if ctrl.nstates else [],
        "closed_loop_poles": closed_loop_poles(spec.params, ctrl).tolist(),
        "stable": is_stable(spec.params, ctrl),
        "robust_linear": {c.label: is_stable(c.linear_params, ctrl) for c in robust_cases(spec)},
    }
    if tuple(ctrl.input_labels) == ("tilt_error",):
        per_deg = peak_voltage_per_deg(spec.params, ctrl)
        info["linear_peak_voltage_per_deg"] = per_deg
        info["linear_tilt_inside_supply_deg"] = spec.supply_v / per_deg if per_deg else math.inf
    info["margins"] = margins(linear_plant(spec.params), ctrl).headline()
    info["robust_margin"] = robust_margin(spec.params, ctrl, uncertainty_set(spec)).to_dict()
    return info


def _lqg(spec: DesignSpec, result: DesignResult, report: dict[str, Any], progress: Any) -> None:
    """The lqg search: its controller on ``result``, its figures in ``report``."""
    res = search(spec, progress)
    b = res.best
    desc = (
        f"{spec.description} LQR state feedback on (theta, theta_dot, phi_dot) from "
        f"{', '.join(spec.inputs)}; weights found by the bounded search: q_z = "
        f"{b.mode_weight:g} (unstable-mode coordinate), q_w = {b.wheel_speed_weight:g} "
        f"(flywheel speed), R = {spec.lqg.control_weight:g}; gain K = "  # type: ignore[union-attr]
        f"[{', '.join(f'{k:.6g}' for k in b.gain)}]."
    ).strip()
    result.controllers.append(("", res.controller, desc))
    report["search"] = {
        "candidates": [c.__dict__ for c in res.candidates],
        "best": b.__dict__,
        "cut_by_time": res.cut_by_time,
        "wall_s": res.wall_s,
    }
    report["weights"] = {
        "mode_weight": b.mode_weight,
        "wheel_speed_weight": b.wheel_speed_weight,
        "control_weight": spec.lqg.control_weight,  # type: ignore[union-attr]
        "tilt_weight": spec.lqg.tilt_weight,  # type: ignore[union-attr]
        "tilt_rate_weight": spec.lqg.tilt_rate_weight,  # type: ignore[union-attr]
    }


def _hinf(spec: DesignSpec, result: DesignResult, report: dict[str, Any], progress: Any) -> None:
    """The hinf synthesis and reductions, then one run from each capture target per controller.

    The synthesis cannot aim at a capture angle (the weights decide the controller), so the
    targets are checked, not searched for: ``report["targets"]`` holds
    :func:`~.evaluate.check_targets` of every controller written.
    """
    assert spec.hinf is not None
    res_h = hinf_design(spec.params, spec.hinf, spec.name)
    desc = (
        f"{spec.description} Mixed-sensitivity H-infinity (theta only), central suboptimal "
        f"controller at gamma = {res_h.gamma:.6g} ({spec.hinf.gamma_factor:g} x the optimal "
        f"{res_h.gamma_optimal:.6g})."
    ).strip()
    result.controllers.append(("", res_h.controller, desc))
    for method, kr in res_h.reduced.items():
        result.controllers.append(
            (
                f"_{method}",
                kr,
                f"{spec.name} reduced to order {kr.nstates} by "
                f"reduction.reduce(method={method!r}).",
            )
        )
    report["hinf"] = {
        "gamma_optimal": res_h.gamma_optimal,
        "gamma": res_h.gamma,
        "rcond": res_h.rcond,
        "reduction_errors": res_h.reduction_errors,
    }
    report["targets"] = {}
    for suffix, ctrl, _ in result.controllers:
        name = spec.name + suffix
        checks = check_targets(ctrl, spec, name=name)
        report["targets"][name] = checks
        if progress is not None:
            for key, c in checks.items():
                progress(f"{name}: targets.{key} = {c['target_deg']:g} deg: {c['outcome']}")


def design(spec: DesignSpec, progress: Callable[[str], None] | None = None) -> DesignResult:
    """Run a design specification.

    Parameters
    ----------
    spec : DesignSpec
        From :func:`load_spec`.
    progress : callable, optional
        Called with one line of text per step (the lqg search reports each candidate, hinf each
        target check).

    Returns
    -------
    DesignResult
    """
    result = DesignResult(spec)
    report: dict[str, Any] = {"name": spec.name, "method": spec.method, "bounds": _bounds(spec)}
    report["uncertainty"] = uncertainty_set(spec).to_dict()
    source = f"sbtwb design {spec.path}" if spec.path else "sbtwb design"
    if spec.method == "lqg":
        _lqg(spec, result, report, progress)
    else:
        _hinf(spec, result, report, progress)
    report["controllers"] = {
        spec.name + suffix: _linear_checks(spec, ctrl) for suffix, ctrl, _ in result.controllers
    }
    report["source"] = source
    result.report = report
    return result


def _clean(x: np.ndarray) -> np.ndarray:
    """Round-off noise below 1e-14 of the largest entry set to zero (stable files)."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return x
    scale = float(np.max(np.abs(x))) or 1.0
    return np.where(np.abs(x) < 1e-14 * scale, 0.0, x)


def write_controllers(result: DesignResult, out: str | Path) -> list[Path]:
    """Write the design's controllers: ``out`` and ``STEM_METHOD.toml`` beside it per reduction.

    Each controller's ``name`` is the spec's (``NAME_METHOD`` for a reduction), whatever the
    file is called. Returns the paths written (each atomically).
    """
    out = Path(out)
    paths = []
    spec = result.spec
    source = result.report.get("source", "sbtwb design")
    for suffix, ctrl, desc in result.controllers:
        path = out if not suffix else out.with_name(out.stem + suffix + out.suffix)
        name = spec.name + suffix
        sys = control.ss(
            _clean(ctrl.A),
            _clean(ctrl.B),
            _clean(ctrl.C),
            _clean(ctrl.D),
            inputs=list(ctrl.input_labels),
            outputs=["voltage"],
        )
        save(sys, path, name=name, description=desc, source=source, inputs=list(spec.inputs))
        paths.append(path)
    return paths
