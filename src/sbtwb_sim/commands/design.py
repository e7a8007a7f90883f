"""``sbtwb design SPEC.toml --out PATH``: design a controller from a specification file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

ORDER = 36

__all__ = ["ORDER", "register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``design`` subcommand."""
    parser = subparsers.add_parser(
        "design",
        help="design a controller (lqg or hinf) from a specification file",
        description=(
            "Design a balance controller from a specification file (format: designs/README.md) "
            "and write it as a controller file. Method lqg: LQR state feedback on (theta, "
            "theta_dot, phi_dot), its weights found by a bounded search that scores each "
            "candidate by its capture angles in MuJoCo against the targets. Method hinf: "
            "mixed-sensitivity H-infinity synthesis on theta alone (the paper's structure), "
            "then reduced; each reduction is written beside PATH as STEM_METHOD.toml, and each "
            "controller is checked by one run from each capture target (a warning names a "
            "target missed). Every controller is named by the spec's name (NAME_METHOD for a "
            "reduction). Prints the physical bounds and each controller's linear checks, among "
            "them the robust margin over the uncertainty set (the spec's [uncertainty] table, "
            "--uncertainty's intervals, or the box of [robustness]): the smallest damping ratio "
            "of the linear loop over the set's corners and the largest payload kept."
        ),
    )
    parser.add_argument(
        "spec", metavar="SPEC", help="a name from designs/ or a path to a design specification"
    )
    parser.add_argument("--out", required=True, metavar="PATH", help="controller file to write")
    parser.add_argument(
        "--params",
        metavar="FILE",
        help="a parameter file (TOML, [bike] table; e.g. from 'sbtwb identify'): the design "
        "plant, under the spec's own [plant] keys (instead of Table I)",
    )
    parser.add_argument(
        "--uncertainty",
        metavar="PARAMS",
        default=None,
        help="a parameter file with [intervals] NAME = [lo, hi] (as sbtwb identify writes it): "
        "its bicycle parameters' intervals replace the spec's uncertainty set's (the payload's "
        "stay; the nominal bicycle is the spec's [plant])",
    )
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.set_defaults(run=_run)


def _with_params(spec: Any, params_file: str) -> Any:
    """The spec with the parameter file's bicycle under its own ``[plant]`` keys."""
    from dataclasses import replace

    from ..fileio import read_toml
    from ..plant import PARAMETER_KEYS, load_parameters, read_bike

    base = load_parameters(params_file)
    table: dict[str, Any] = {}
    if spec.path is not None:
        _, doc = read_toml(spec.path, "a design file")
        table = doc.get("plant", {})
    params, _ = read_bike(table, file=str(spec.path), where="plant", keys=PARAMETER_KEYS, base=base)
    return replace(spec, params=params)


def _adjusted_spec(spec: Any, args: argparse.Namespace) -> Any:
    """The spec with ``--params``' bicycle as its plant and ``--uncertainty``'s intervals."""
    if args.params:
        spec = _with_params(spec, args.params)
    if args.uncertainty is not None:
        from dataclasses import replace

        from ..design import uncertainty_set
        from ..design.uncertainty import read_intervals_file

        base = uncertainty_set(spec)
        spec = replace(spec, uncertainty=read_intervals_file(args.uncertainty, base))
    return spec


def _run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..fileio import check_file_target

    out = Path(args.out)
    if out.suffix != ".toml":
        raise InputError("must be a .toml file", key="--out", value=args.out)
    check_file_target(out)  # before the design, which takes minutes, and its imports
    from ..design import design, load_spec, write_controllers
    from ._common import dumps

    spec = _adjusted_spec(load_spec(args.spec), args)

    def progress(text: str) -> None:
        print(f"  {text}", file=sys.stderr, flush=True)

    print(
        f"designing {spec.name} ({spec.method}) from {args.spec} ...", file=sys.stderr, flush=True
    )
    result = design(spec, progress)
    paths = write_controllers(result, out)
    rep = result.report
    rep["written"] = [str(p) for p in paths]
    _missed_targets(rep, args.spec)
    if args.json:
        print(dumps(rep))
        return 0
    b = rep["bounds"]
    print(
        f"bounds at {spec.supply_v:g} V: static {b['static_bound_deg']:.3f} deg, with back-EMF "
        f"(linear) {b['linear_capture_bound_deg']:.3f} deg"
        + (
            f", current limit {spec.current_limit_a:g} A: {b['current_limit_bound_deg']:.3f} deg"
            if "current_limit_bound_deg" in b
            else ""
        )
    )
    if "weights" in rep:
        w = rep["weights"]
        best = rep["search"]["best"]
        caps = ", ".join(f"{k} {v:.3f}" for k, v in best["captures_deg"].items())
        print(
            f"weights found: q_z = {w['mode_weight']:g}, q_w = {w['wheel_speed_weight']:g} "
            f"({len(rep['search']['candidates'])} candidates"
            + (", cut by max_seconds" if rep["search"]["cut_by_time"] else "")
            + f"); captures {caps}; score {best['score']:.3f}"
        )
    if "hinf" in rep:
        h = rep["hinf"]
        print(f"gamma: optimal {h['gamma_optimal']:.4g}, synthesised at {h['gamma']:.4g}")
        for method, why in h["reduction_errors"].items():
            print(f"reduction {method} not done: {why}")
    for name, info in rep["controllers"].items():
        line = (
            f"{name}: order {info['order']}, linear loop "
            f"{'stable' if info['stable'] else 'NOT stable'}, robust cases stable "
            f"{sum(bool(v) for v in info['robust_linear'].values())}/{len(info['robust_linear'])}"
        )
        if "linear_peak_voltage_per_deg" in info:
            line += (
                f", linear peak |U| {info['linear_peak_voltage_per_deg']:.2f} V per deg "
                f"(inside the supply up to {info['linear_tilt_inside_supply_deg']:.2f} deg)"
            )
        line += _margin_text(info["robust_margin"])
        checks = rep.get("targets", {}).get(name, {})
        if checks:
            met = sum(bool(c["met"]) for c in checks.values())
            line += f", capture targets met {met}/{len(checks)}"
        print(line)
    for p in paths:
        print(f"wrote {p}")
    return 0


def _margin_text(m: dict) -> str:
    """The robust margin's part of a controller's line."""
    capped = ">= " if m["payload_capped"] else ""
    return (
        f", robust margin: damping ratio {m['min_damping_ratio']:.3f} at its worst corner "
        f"({m['worst_corner']}; {m['stable_corners']}/{m['corners']} corners stable), largest "
        f"payload kept {capped}{m['largest_payload_kg']:.2f} kg nominal, "
        f"{m['largest_payload_robust_kg']:.2f} kg at every corner"
    )


def _missed_targets(rep: dict, spec_file: str) -> None:
    """One warning line on stderr per capture target a controller misses (method hinf)."""
    for name, checks in rep.get("targets", {}).items():
        for key, c in checks.items():
            if not c["met"]:
                print(
                    f"warning: {spec_file}: targets.{key} = {c['target_deg']:g}: not met by "
                    f"{name} (the run from {c['target_deg']:g} deg ends {c['outcome']}; method "
                    f"{rep['method']} checks the capture targets, it does not aim at them)",
                    file=sys.stderr,
                    flush=True,
                )
