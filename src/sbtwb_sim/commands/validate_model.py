"""``sbtwb validate-model``: MuJoCo's linearisation about the upright next to eq. (5).

Exit code 0 when every entry of A and B is within 1 % of eq. (5), every zero entry of eq. (5)
stays zero (``|x| < 1e-9`` of the matrix's largest entry) and the committed ``models/sbtwb.xml``
is ``mjcf_xml()`` of the parameters; 1 otherwise; 2 on bad input.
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

    from ..plant import BikeParameters, plant_matrices
    from ..sim.model import (
        MODEL_PATH,
        linearize,
        load_model,
        load_model_file,
        mjcf_xml,
        motor_constant,
    )

    p = params or BikeParameters()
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


def run(args: argparse.Namespace) -> int:
    """Print the comparison; 0 if it passes, 1 if not."""
    from ..formatting import dumps

    if getattr(args, "write_model", False):
        _write_model(args)
    params = None
    if args.params:
        from ..plant import load_parameters

        params = load_parameters(args.params)
    result = compare(params)
    print(dumps(result) if args.json else _table(result))
    return 0 if result["ok"] else 1


def _write_model(args: argparse.Namespace) -> None:
    """``--write-model``: ``models/sbtwb.xml`` rewritten as ``mjcf_xml()`` of Table I."""
    import sys

    from ..errors import InputError
    from ..fileio import write_atomic
    from ..sim.model import MODEL_PATH, mjcf_xml

    if args.params:
        raise InputError(
            f"{REGENERATE_FILE} is the model of Table I; --write-model takes no --params",
            key="--write-model",
        )
    try:
        write_atomic(MODEL_PATH, mjcf_xml())
    except OSError as exc:
        raise InputError(
            f"cannot write ({exc.strerror})", key="--write-model", value=str(MODEL_PATH)
        ) from None
    print(f"wrote {MODEL_PATH}", file=sys.stderr)
