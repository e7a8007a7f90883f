"""``sbtwb validate --out DIR``: the MuJoCo simulation against the linear model, as a report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..settings import SUPPLY_V

ORDER = 34

__all__ = ["ORDER", "register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``validate`` subcommand."""
    parser = subparsers.add_parser(
        "validate",
        help=f"nonlinear (MuJoCo) against linear: NRMS errors, {SUPPLY_V:g} V runs, capture angles",
        description=(
            "Compare the MuJoCo bicycle with the linear model of eq. (5): for paper_r15, "
            "paper_dpp5, paper_dpp4 and the project's own balanced-truncation 4th order, theta(t) "
            "from 1 deg with ideal actuator and sensor against the LTI closed-loop prediction "
            "and against the discrete-time linear loop (ZOH plant at the loop rate, the same "
            "discretised controller and delay): normalised RMS errors over 5 s, the discrete one "
            "checked against 1e-5, the continuous one reported against 1 %; the same with the "
            f"{SUPPLY_V:g} V supply; and the "
            f"capture angle of every controller at {SUPPLY_V:g} V. Writes DIR/report.md, "
            "DIR/validation.json and one PNG overlay per controller. Progress on stderr: each "
            "step's line above a progress bar with the time left (with the campaign extra's "
            "tqdm). Exit code 1 when a controller fails the discrete-loop check, 130 when "
            "interrupted (DIR is then left as it was)."
        ),
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    parser.add_argument(
        "--jobs",
        type=int,
        default=2,
        metavar="N",
        help="processes for the capture-angle searches (default 2; 1 runs them in this process)",
    )
    from ._common import add_loop_options

    wheels_help = (
        f"wheels: also run every controller on the bicycle on its wheels ({SUPPLY_V:g} V, 1 deg) "
        "and "
        "report the NRMS of theta against the hinge model (target 2 %%)"
    )
    add_loop_options(parser, "model", model={"help": wheels_help, "choices": ("hinge", "wheels")})
    add_loop_options(parser, "anti_windup", "current_limit_a")
    parser.set_defaults(run=_run)


class _Progress:
    """The stage lines on stderr above a progress bar with an ETA (tqdm, when installed)."""

    def __init__(self, total: int) -> None:
        try:
            from tqdm import tqdm
        except ImportError:  # tqdm comes with the campaign extra; without it, the lines alone
            self.bar = None
        else:
            self.bar = tqdm(total=total, unit="step", desc="validate", file=sys.stderr)

    def __call__(self, line: str) -> None:
        if self.bar is None:
            print(line, file=sys.stderr, flush=True)
            return
        self.bar.write(line, file=sys.stderr)
        if not line.rstrip().endswith("..."):  # a stage's announcement is not a step
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..fileio import staged_folder

    if args.jobs < 1:
        raise InputError("must be at least 1", key="--jobs", value=args.jobs)
    with staged_folder(args.out) as stage:  # Ctrl-C leaves no half-written folder
        status = _build(args, stage)
    print(f"report written to {Path(args.out) / 'report.md'}", file=sys.stderr)
    return status


def _build(args: argparse.Namespace, out: Path) -> int:
    """The comparisons, the capture angles and the files, written into ``out``."""
    from ..fileio import write_atomic
    from ..formatting import dumps
    from ..validation.linear import DISCRETE_NRMS_TARGET
    from ..validation.report import (
        failing_controllers,
        report_markdown,
        run_validation,
        validation_data,
        validation_steps,
    )
    from ._common import loop_settings

    loop = loop_settings(args)
    anti_windup, limit = loop.anti_windup, loop.current_limit_a
    progress = _Progress(validation_steps(loop.model == "wheels"))
    try:
        run = run_validation(
            out,
            anti_windup=anti_windup,
            current_limit_a=limit,
            jobs=args.jobs,
            wheels=loop.model == "wheels",
            progress=progress,
        )
    finally:
        progress.close()
    loop_line = (
        f"Loop: anti-windup `{anti_windup}`, driver current limit "
        f"{'none' if limit is None else f'{limit:g} A'} (`--anti-windup`, `--current-limit-a`)."
    )
    write_atomic(out / "validation.json", dumps(validation_data(run)) + "\n")
    write_atomic(out / "report.md", report_markdown(run, loop_line))
    failing = failing_controllers(run)
    if failing:
        print(
            f"validation FAILED: NRMS against the discrete-time linear loop above "
            f"{DISCRETE_NRMS_TARGET:g} for {', '.join(failing)}",
            file=sys.stderr,
        )
        return 1
    return 0
