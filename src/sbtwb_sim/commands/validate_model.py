"""``sbtwb validate-model``: MuJoCo's linearisation about the upright next to eq. (5).

``--model hinge`` (default): exit code 0 when every entry of A and B is within 1 % of eq. (5),
every zero entry of eq. (5) stays zero (``|x| < 1e-9`` of the matrix's largest entry) and the
committed ``models/sbtwb.xml`` is ``mjcf_xml()`` of the parameters; 1 otherwise; 2 on bad input.

``--model wheels``: the bicycle on its wheels (``models/sbtwb_wheels.xml``), linearised with
``mjd_transitionFD`` and reduced to the roll dynamics (:mod:`sbtwb_sim.sim.wheels_linear`); every
difference from eq. (5) must be explained by the named effects (crown radius, contact compliance,
wheel inertia) computed in closed form, and the committed file must be current.
"""

from __future__ import annotations

import argparse
from typing import Any

ORDER = 40

REL_TOL = 0.01
"""Largest accepted relative error of a non-zero entry."""

ZERO_TOL = 1e-9
"""A zero entry of eq. (5) must stay below this fraction of the matrix's largest entry."""

STATES = ("theta", "theta_dot", "phi_dot")

REGENERATE_FILE = "models/sbtwb.xml"
REGENERATE_COMMAND = "sbtwb validate-model --write-model"
"""The command that rewrites ``models/sbtwb.xml`` from ``mjcf_xml()`` (named in the warning)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``validate-model`` subcommand."""
    parser = subparsers.add_parser(
        "validate-model",
        help="compare MuJoCo's linearisation of models/sbtwb.xml with eq. (5)",
        description=(
            "Linearise the MuJoCo bicycle (MJCF generated from the parameters, dcmotor actuator) "
            "about the upright by central differences of mj_forward, in the states [theta, "
            "theta_dot, phi_dot] with the motor voltage as input, and print it next to the "
            "paper's eq. (5) with the relative error of every entry. Exit 1 unless every entry "
            f"is within {REL_TOL:.0%} and the zero entries stay zero."
        ),
    )
    parser.add_argument("--json", action="store_true", help="print the comparison as JSON")
    from ._common import add_loop_options

    model_help = (
        "hinge: models/sbtwb.xml (default); wheels: models/sbtwb_wheels.xml, the bicycle on "
        "two wheels on a floor, each difference from eq. (5) explained by a named effect"
    )
    add_loop_options(parser, "model", model={"help": model_help})
    parser.add_argument(
        "--params",
        metavar="TOML",
        help="bicycle parameters (a [bike] table, SI units); default: Table I of the paper",
    )
    parser.add_argument(
        "--write-model",
        action="store_true",
        help=f"first regenerate {REGENERATE_FILE} from Table I (mjcf_xml(); atomically), then "
        "compare",
    )
    parser.set_defaults(run=run)


def compare(params: Any = None) -> dict[str, Any]:
    """The comparison as a JSON-ready mapping (see :func:`run`).

    Parameters
    ----------
    params : BikeParameters, optional
        Defaults to Table I.

    Returns
    -------
    dict
        ``{"ok", "model_file_current", "rel_tol", "zero_tol", "max_rel_error", "model",
        "entries": [{"matrix", "row", "col", "mujoco", "eq5", "rel_error", "zero", "ok"}],
        "notes"}``. ``ok`` also needs ``models/sbtwb.xml`` to equal ``mjcf_xml()`` (default
        parameters only).
    """
    import numpy as np

    from ..plant import bike_or_default, plant_matrices
    from ..sim.model import (
        MODEL_PATH,
        linearize,
        load_model,
        load_model_file,
        mjcf_xml,
        motor_constant,
    )

    p = bike_or_default(params)
    if params is None and not MODEL_PATH.is_file():
        from ..errors import InputError

        raise InputError(
            f"missing; regenerate it with `{REGENERATE_COMMAND}`", file=str(MODEL_PATH)
        )
    model = (
        load_model_file(MODEL_PATH, supply_v=None)
        if params is None
        else load_model(p, supply_v=None)
    )
    A_mj, B_mj = linearize(model)
    A5, B5, _, _ = plant_matrices(p)
    entries: list[dict[str, Any]] = []
    for label, mj, ref in (("A", A_mj, A5), ("B", B_mj, B5)):
        scale = float(np.max(np.abs(ref)))
        for (i, j), r in np.ndenumerate(ref):
            m = float(mj[i, j])
            if r == 0.0:
                ok = abs(m) < ZERO_TOL * scale
                rel = None
            else:
                rel = abs(m - r) / abs(r)
                ok = rel <= REL_TOL
            entries.append(
                {
                    "matrix": label,
                    "row": STATES[i],
                    "col": STATES[j] if label == "A" else "U",
                    "mujoco": m,
                    "eq5": float(r),
                    "rel_error": rel,
                    "zero": r == 0.0,
                    "ok": bool(ok),
                }
            )
    rels = [e["rel_error"] for e in entries if e["rel_error"] is not None]
    current = params is not None or MODEL_PATH.read_text(encoding="utf-8") == mjcf_xml()
    notes = [
        "MuJoCo's dcmotor uses one constant K = sqrt(Km Ke) for torque and back-EMF; "
        f"K = {motor_constant(p):.6g} (Km = {p.Km:g}, Ke = {p.Ke:g})",
        "no inductance: the current is algebraic, as in eq. (5)",
        "row theta is d theta/dt = theta_dot by the choice of states; the other rows are "
        "central differences of MuJoCo's qacc (mj_forward)",
    ]
    return {
        "ok": all(e["ok"] for e in entries) and current,
        "model_file_current": current,
        "rel_tol": REL_TOL,
        "zero_tol": ZERO_TOL,
        "max_rel_error": max(rels) if rels else 0.0,
        "model": str(MODEL_PATH) if params is None else "generated from --params",
        "entries": entries,
        "notes": notes,
    }


def _table(result: dict[str, Any]) -> str:
    lines = [
        "MuJoCo linearisation about the upright vs eq. (5); states [theta, theta_dot, phi_dot], "
        "input U [V]",
        f"model: {result['model']}",
        "",
        f"{'entry':<24} {'MuJoCo':>15} {'eq. (5)':>15} {'rel. error':>11}  ok",
    ]
    for e in result["entries"]:
        name = f"{e['matrix']}[{e['row']}, {e['col']}]"
        if e["zero"]:
            err = "zero" if e["ok"] else "NOT ZERO"
        else:
            err = f"{e['rel_error']:.2e}"
        lines.append(
            f"{name:<24} {e['mujoco']:>15.8g} {e['eq5']:>15.8g} {err:>11}  "
            f"{'yes' if e['ok'] else 'NO'}"
        )
    lines.append("")
    lines.extend(f"note: {n}" for n in result["notes"])
    if not result["model_file_current"]:
        lines.append(
            f"{REGENERATE_FILE} differs from mjcf_xml() of Table I: regenerate it with "
            f"`{REGENERATE_COMMAND}`"
        )
    verdict = "PASS" if result["ok"] else "FAIL"
    lines.append(
        f"{verdict}: largest relative error {result['max_rel_error']:.2e} "
        f"(limit {result['rel_tol']:.0%}), zero entries below {result['zero_tol']:g} of the scale"
    )
    return "\n".join(lines)


def compare_wheels(params: Any = None) -> dict[str, Any]:
    """The wheels model's comparison (:func:`sbtwb_sim.sim.wheels_linear.wheels_comparison`).

    ``ok`` also needs ``models/sbtwb_wheels.xml`` to equal ``wheels_mjcf_xml()`` (default
    parameters only).
    """
    from ..sim.wheels import WHEELS_MODEL_PATH, wheels_mjcf_xml
    from ..sim.wheels_linear import wheels_comparison

    result = wheels_comparison(params)
    current = (
        params is not None or WHEELS_MODEL_PATH.read_text(encoding="utf-8") == wheels_mjcf_xml()
    )
    result["model_file_current"] = current
    result["ok"] = bool(result["ok"]) and current
    result["model"] = str(WHEELS_MODEL_PATH) if params is None else "generated from --params"
    return result


def _wheels_table(result: dict[str, Any]) -> str:
    from ..sim.wheels_linear import EFFECTS

    short = {EFFECTS[0]: "crown", EFFECTS[1]: "sink", EFFECTS[2]: "friction"}
    lines = [
        "The wheels model linearised about the upright (mjd_transitionFD, reduced to the roll "
        "dynamics) vs eq. (5); states [theta, theta_dot, phi_dot], input U [V]",
        f"model: {result['model']}",
        "",
        f"{'entry':<24} {'eq. (5)':>12} {'MuJoCo':>12} {'difference':>11} "
        + " ".join(f"{short[e]:>10}" for e in EFFECTS)
        + f" {'unexplained':>11}  ok",
    ]
    for e in result["entries"]:
        name = f"{e['matrix']}[{e['row']}, {e['col']}]"
        effects = " ".join(f"{e['effects'][k]:>10.3g}" for k in EFFECTS)
        lines.append(
            f"{name:<24} {e['eq5']:>12.7g} {e['mujoco']:>12.7g} {e['difference']:>11.3g} "
            f"{effects} {e['unexplained']:>11.2g}  {'yes' if e['ok'] else 'NO'}"
        )
    lines.append("")
    slow = ", ".join(f"{v.real:.5g}" for v in result["eigenvalues"][:3])
    ref = ", ".join(f"{v.real:.5g}" for v in result["eigenvalues_eq5"])
    lines.append(f"slow roll poles [1/s]: {slow} (eq. (5): {ref})")
    lines.append(
        f"crown radius: gravity moment (B - M rho) g, factor {result['crown_factor']:.6f} on the "
        "gravity entries"
    )
    lines.append(
        f"contact compliance: tyre sink {result['sink_m'] * 1e6:.3g} um (settled; MuJoCo's rest "
        f"formula {result['sink_predicted_m'] * 1e6:.3g} um); soft friction with MuJoCo's "
        f"regulariser R = {result['friction_regularizer']:.4g}"
    )
    change = result["wheel_inertia_change"]
    if change is None:
        lines.append("wheel inertia: predicted zero at rest (unchecked: doubled wheels too heavy)")
    else:
        lines.append(
            f"wheel inertia: predicted zero at rest; doubling the wheels' mass and inertia changes "
            f"the entries by {change:.2g} of the scale (limit {result['wheel_inertia_tol']:g})"
        )
    lines.append(
        "lateral, roll, yaw and flywheel states decouple from the rest to "
        f"{result['decoupling']:.2g}"
    )
    if not result["model_file_current"]:
        lines.append(
            "models/sbtwb_wheels.xml differs from wheels_mjcf_xml(): regenerate it with "
            "sbtwb validate-model --model wheels --write-model"
        )
    verdict = "PASS" if result["ok"] else "FAIL"
    lines.append(
        f"{verdict}: every difference explained to {result['explain_rel']:.0%} of itself or "
        f"{result['explain_abs']:g} of the matrix scale"
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the comparison; 0 if it passes, 1 if not."""
    from ..formatting import dumps

    if getattr(args, "write_model", False):
        _write_model(args)
    params = None
    if args.params:
        from ..plant import load_parameters

        params = load_parameters(args.params)
    if getattr(args, "model", "hinge") == "wheels":
        result = compare_wheels(params)
        print(dumps(result) if args.json else _wheels_table(result))
        return 0 if result["ok"] else 1
    result = compare(params)
    print(dumps(result) if args.json else _table(result))
    return 0 if result["ok"] else 1


def _write_model(args: argparse.Namespace) -> None:
    """``--write-model``: ``models/sbtwb.xml`` rewritten as ``mjcf_xml()`` of Table I (with
    ``--model wheels``: ``models/sbtwb_wheels.xml`` as ``wheels_mjcf_xml()``)."""
    import sys

    from ..errors import InputError
    from ..fileio import write_atomic
    from ..sim.model import MODEL_PATH, mjcf_xml

    path, text = MODEL_PATH, mjcf_xml
    if getattr(args, "model", "hinge") == "wheels":
        from ..sim.wheels import WHEELS_MODEL_PATH, wheels_mjcf_xml

        path, text = WHEELS_MODEL_PATH, wheels_mjcf_xml
    if args.params:
        raise InputError(
            f"{REGENERATE_FILE} is the model of Table I; --write-model takes no --params",
            key="--write-model",
        )
    try:
        write_atomic(path, text())
    except OSError as exc:
        raise InputError(
            f"cannot write ({exc.strerror})", key="--write-model", value=str(path)
        ) from None
    print(f"wrote {path}", file=sys.stderr)
