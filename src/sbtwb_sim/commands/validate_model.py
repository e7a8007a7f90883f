"""``sbtwb validate-model``: MuJoCo's linearisation about the upright next to eq. (5).

``--model hinge`` (default): exit code 0 when every entry of A and B is within 1 % of eq. (5),
every zero entry of eq. (5) stays zero (``|x| < 1e-9`` of the matrix's largest entry) and the
committed ``models/sbtwb.xml`` is ``mjcf_xml()`` of the parameters; 1 otherwise; 2 on bad input.

``--model wheels``: the bicycle on its wheels (``models/sbtwb_wheels.xml``), linearised with
``mjd_transitionFD`` and reduced to the roll dynamics
(:mod:`sbtwb_sim.validation.wheels_linear`); every difference from eq. (5) must be explained by
the named effects (crown radius, contact compliance, wheel inertia) computed in closed form, and
the committed file must be current.

``--model steer``: the bicycle with steering (the ``steer`` model kind) built from a benchmark
parameter file (``--params``, default ``params/benchmark_bicycle.toml``), its lean-steer
eigenvalues at ``--speeds`` (default every 0.5 m/s from 0 to 10 m/s) and its weave and capsize
speeds against the Whipple benchmark (:mod:`sbtwb_sim.validation.steer_report`); exit 1 unless
every eigenvalue and both speeds are within 2 %.
"""

from __future__ import annotations

import argparse
from typing import Any

ORDER = 40

REL_TOL = 0.01
"""Largest accepted relative error of a non-zero entry (the library's ``REL_TOL``, named here so
that ``--help`` needs no MuJoCo import; a test checks the two agree)."""

GENERATED_LABEL = "generated from --params"
"""The ``model`` entry of a comparison on ``--params``."""

REGENERATE_FILE = "models/sbtwb.xml"
REGENERATE_COMMAND = "sbtwb validate-model --write-model"
"""The command that rewrites ``models/sbtwb.xml`` from ``mjcf_xml()`` (named in the warning)."""

STEER = "steer"
"""The ``--model`` value of the bicycle with steering, compared with the Whipple benchmark."""

MAX_SPEED_M_S = 50.0
"""The largest forward speed ``--speeds`` accepts [m/s]."""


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
            f"is within {REL_TOL:.0%} and the zero entries stay zero. With --model steer: the "
            "bicycle with steering linearised about straight running at each of --speeds, its "
            "four lean-steer eigenvalues paired with the Whipple benchmark's (Meijaard et al. "
            "2007) and its weave and capsize speeds beside the benchmark's; exit 1 unless every "
            "|dlambda| / max(|lambda|, 1/s) and both speeds are within 2 %."
        ),
    )
    parser.add_argument("--json", action="store_true", help="print the comparison as JSON")
    from ..settings import MODEL_KIND_NAMES
    from ._common import add_loop_options

    model_help = (
        "hinge: models/sbtwb.xml (default); wheels: models/sbtwb_wheels.xml, the bicycle on "
        "two wheels on a floor, each difference from eq. (5) explained by a named effect; "
        "steer: the bicycle with steering, its lean-steer eigenvalues and weave and capsize "
        "speeds against the Whipple benchmark (Meijaard et al. 2007), each within 2 %%"
    )
    choices = tuple(dict.fromkeys((*MODEL_KIND_NAMES, STEER)))
    add_loop_options(parser, "model", model={"help": model_help, "choices": choices})
    parser.add_argument(
        "--params",
        metavar="TOML",
        help="bicycle parameters (a [bike] table, SI units); default: Table I of the paper. "
        "With --model steer: a benchmark parameter file (the symbols of Meijaard et al. 2007, "
        "Table 1); default params/benchmark_bicycle.toml",
    )
    parser.add_argument(
        "--speeds",
        metavar="V1,V2,...",
        help="with --model steer: the forward speeds [m/s] (default every 0.5 m/s from 0 to 10)",
    )
    parser.add_argument(
        "--png",
        metavar="PATH",
        help="with --model steer: also write the root locus against speed (MuJoCo over the "
        "benchmark) as a PNG",
    )
    parser.add_argument(
        "--write-model",
        action="store_true",
        help=f"first regenerate {REGENERATE_FILE} from Table I (mjcf_xml(); atomically), then "
        "compare",
    )
    parser.set_defaults(run=run)


def _compare(params: Any) -> dict[str, Any]:
    """:func:`sbtwb_sim.validation.model.compare_linearization`, its errors in CLI terms."""
    from ..errors import InputError
    from ..validation.model import compare_linearization

    try:
        return compare_linearization(params, generated_label=GENERATED_LABEL)
    except InputError as exc:
        if exc.message != "missing" or exc.file is None:
            raise
        raise InputError(
            f"missing; regenerate it with `{REGENERATE_COMMAND}`", file=exc.file
        ) from None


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


def _wheels_table(result: dict[str, Any]) -> str:
    from ..validation.wheels_linear import EFFECTS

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
    from ..testpoints import reached

    if getattr(args, "model", "hinge") == STEER or _steer_options(args):
        return _run_steer(args)
    if getattr(args, "write_model", False):
        _write_model(args)
    params = None
    if args.params:
        from ..plant import load_parameters

        params = load_parameters(args.params)
    if getattr(args, "model", "hinge") == "wheels":
        from ..validation.model import compare_wheels_linearization

        result = compare_wheels_linearization(params, generated_label=GENERATED_LABEL)
        reached("midway")
        print(dumps(result) if args.json else _wheels_table(result))
        return 0 if result["ok"] else 1
    result = _compare(params)
    reached("midway")
    print(dumps(result) if args.json else _table(result))
    return 0 if result["ok"] else 1


def _write_model(args: argparse.Namespace) -> None:
    """``--write-model``: ``models/sbtwb.xml`` rewritten as ``mjcf_xml()`` of Table I (with
    ``--model wheels``: ``models/sbtwb_wheels.xml`` as ``wheels_mjcf_xml()``)."""
    import sys

    from ..errors import InputError
    from ..fileio import write_atomic
    from ..physics.hinge import MODEL_PATH, mjcf_xml

    path, text = MODEL_PATH, mjcf_xml
    if getattr(args, "model", "hinge") == "wheels":
        from ..physics.wheels_build import WHEELS_MODEL_PATH, wheels_mjcf_xml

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


def parse_speeds(text: str | None) -> tuple[float, ...]:
    """``--speeds``: comma-separated forward speeds in [0, MAX_SPEED_M_S] m/s (the default grid
    when None)."""
    from ..errors import InputError
    from ..validation.steer_report import DEFAULT_SPEEDS_M_S

    if text is None:
        return DEFAULT_SPEEDS_M_S
    try:
        speeds = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise InputError(
            "must be comma-separated numbers of m/s (e.g. 0,2.5,5)", key="--speeds", value=text
        ) from None
    if not all(0.0 <= v <= MAX_SPEED_M_S for v in speeds):  # NaN fails too
        raise InputError(
            f"every speed must lie in [0, {MAX_SPEED_M_S:g}] m/s", key="--speeds", value=text
        )
    return speeds


def _steer_options(args: argparse.Namespace) -> list[tuple[str, str]]:
    """The steer-only options given, as ``(option, value)``."""
    names = (("--speeds", "speeds"), ("--png", "png"))
    return [
        (flag, getattr(args, name)) for flag, name in names if getattr(args, name, None) is not None
    ]


def _run_steer(args: argparse.Namespace) -> int:
    """``--model steer``: the eigenvalues against the benchmark; 0 if within 2 %, else 1."""
    import sys

    from ..errors import InputError

    given = _steer_options(args)
    if getattr(args, "model", "hinge") != STEER:
        raise InputError("only with --model steer", key=given[0][0], value=given[0][1])
    if getattr(args, "write_model", False):
        raise InputError(
            "the steer model is built from --params; it has no committed file to write",
            key="--write-model",
        )
    speeds = parse_speeds(getattr(args, "speeds", None))
    png = None
    if getattr(args, "png", None) is not None:
        from ..fileio import check_file_target

        png = check_file_target(args.png, "--png")
    from ..bicycle.benchmark import load_bicycle
    from ..formatting import dumps
    from ..testpoints import reached
    from ..validation.steer_report import compare_steer, root_locus_png, steer_table

    bicycle = load_bicycle(args.params)
    result = compare_steer(
        bicycle, speeds, progress=lambda line: print(line, file=sys.stderr, flush=True)
    )
    reached("midway")
    if png is not None:
        root_locus_png(result, bicycle, png)
    print(dumps(result) if args.json else steer_table(result))
    return 0 if result["ok"] else 1
