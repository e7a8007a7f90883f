"""``sbtwb campaign FILE --out DIR``: a robustness campaign over uncertain bicycles."""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import sys
from typing import Any

from ..errors import InputError, command_options

ORDER = 36

__all__ = ["ORDER", "register"]

_EXTRA = ("pyarrow", "tqdm")
_MAX_SAMPLES = 1_000_000
"""The largest ``--samples`` (``sbtwb_sim.campaign.spec.MAX_SAMPLES``, checked before the
campaign's libraries are imported)."""

_OPTIONS = {
    "out": "--out",
    "resume": "--resume",
    "samples": "--samples",
    "batch_size": "--batch-size",
    "scheduler": "--scheduler",
    "params": "--params",
}
"""The parameters of ``run_campaign`` and ``check_scheduler`` as this command's options."""
_ADDRESS = re.compile(r"^tcp://[A-Za-z0-9.\-\[\]:]+:\d{1,5}$")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``campaign`` subcommand."""
    parser = subparsers.add_parser(
        "campaign",
        help="a robustness campaign: thousands of uncertain bicycles, outcome probabilities",
        description=(
            "Run a campaign file (campaigns/README.md): sample the uncertain keys, simulate every "
            "sample with every controller in batches (a local process pool, or Dask), and write "
            "DIR/runs.parquet (one row per sample and controller), DIR/summary.json, "
            "DIR/report.md with PNG figures and DIR/worst.rrd (the worst runs, simulated again). "
            "Every finished batch is saved at once in DIR/batches/: after Ctrl-C or a crash, "
            "--resume continues without recomputing it. Needs the 'campaign' extra "
            "(pip install -e '.[campaign]'). Exit code 0 when done, 1 when a worker died "
            "(continue with --resume), 2 for bad input, 130 when interrupted."
        ),
    )
    parser.add_argument(
        "campaign", metavar="FILE", help="a name from campaigns/ or a path to a campaign file"
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="the output folder")
    parser.add_argument(
        "--samples", type=int, metavar="N", help="number of samples (overrides the file's)"
    )
    parser.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes (default: the number of CPUs; 1 runs in this process)",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--dask-local",
        type=int,
        metavar="N",
        help="run the batches on a dask.distributed LocalCluster of N worker processes",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the batches on the Dask cluster of the scheduler at tcp://HOST:PORT",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted campaign in DIR (same file, --samples and controllers)",
    )
    parser.add_argument(
        "--controller",
        action="append",
        metavar="NAME",
        help="a controller name or file; repeat for several; replaces the campaign's list",
    )
    parser.add_argument(
        "--params",
        metavar="FILE",
        help="a parameter file (TOML, [bike] table; e.g. from 'sbtwb identify'): the nominal "
        "bicycle, replacing the base scenario's [scenario] params; the base scenario's own [bike] "
        "keys and the sampled bike.KEY still override it",
    )
    parser.add_argument(
        "--batch-size",
        type=int,
        metavar="N",
        help="runs per batch (overrides the file's; the results do not depend on it)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print summary.json's document; no progress bar"
    )
    parser.set_defaults(run=_run)


def _check_extra(dask: bool) -> None:
    missing = [m for m in _EXTRA if importlib.util.find_spec(m) is None]
    if dask and importlib.util.find_spec("distributed") is None:
        missing.append("dask[distributed]")
    if missing:
        raise InputError(
            f"needs the 'campaign' extra: pip install -e '.[campaign]' (missing: "
            f"{', '.join(missing)})",
            key="sbtwb campaign",
        )


def _positive(value: int | None, option: str, maximum: int) -> None:
    if value is not None and not 1 <= value <= maximum:
        raise InputError(f"must be between 1 and {maximum}", key=option, value=value)


def _run(args: argparse.Namespace) -> int:
    with command_options(_OPTIONS):
        return _campaign(args)


def _campaign(args: argparse.Namespace) -> int:
    _check_extra(args.dask_local is not None or args.scheduler is not None)
    _positive(args.samples, "--samples", _MAX_SAMPLES)  # before the heavy imports below
    _positive(args.workers, "--workers", 1024)
    _positive(args.dask_local, "--dask-local", 1024)
    _positive(args.batch_size, "--batch-size", 100_000)
    if args.scheduler is not None and not _ADDRESS.match(args.scheduler):
        raise InputError("must be tcp://HOST:PORT", key="--scheduler", value=args.scheduler)
    from ..campaign.execute import WorkerLost
    from ..campaign.spec import load_campaign, with_controllers, with_params_file
    from ..loop import SimulationInterrupted

    campaign = load_campaign(args.campaign)
    if args.params:
        campaign = with_params_file(campaign, args.params)
    if args.controller:
        campaign = with_controllers(campaign, args.controller)
    if args.scheduler is not None:
        from ..campaign.execute import check_scheduler

        check_scheduler(args.scheduler)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)

    bar: Any = None

    def on_plan(total: int, done: int) -> None:
        nonlocal bar
        from tqdm import tqdm

        bar = tqdm(
            total=total,
            initial=done,
            unit="run",
            desc=campaign.name,
            file=sys.stderr,
            disable=args.json,
            smoothing=0.1,
        )

    def on_batch(runs: int) -> None:
        if bar is not None:
            bar.update(runs)

    from ..campaign.runner import run_campaign

    try:
        run = run_campaign(
            campaign,
            args.out,
            samples=args.samples,
            workers=workers,
            dask_local=args.dask_local,
            scheduler=args.scheduler,
            resume=args.resume,
            batch_size=args.batch_size,
            on_plan=on_plan,
            on_batch=on_batch,
        )
    except (KeyboardInterrupt, SimulationInterrupted):
        _close(bar)
        print(
            f"sbtwb: interrupted; the finished batches are saved in {args.out}/batches: "
            "continue with --resume",
            file=sys.stderr,
        )
        return 130
    except WorkerLost as exc:
        _close(bar)
        print(
            f"sbtwb: {exc}; the finished batches are saved in {args.out}/batches: "
            "continue with --resume",
            file=sys.stderr,
        )
        return 1
    _close(bar)
    return _finish(run, args)


def _command_line(args: argparse.Namespace) -> str:
    """The command that produced the results (for the report), without --resume and --json."""
    words = ["sbtwb", "campaign", str(args.campaign), "--out", str(args.out)]
    for option in ("samples", "workers", "dask_local", "scheduler", "batch_size", "params"):
        value = getattr(args, option)
        if value is not None:
            words += [f"--{option.replace('_', '-')}", str(value)]
    for name in args.controller or []:
        words += ["--controller", name]
    return " ".join(words)


def _close(bar: Any) -> None:
    if bar is not None:
        bar.close()


def _finish(run: Any, args: argparse.Namespace) -> int:
    import json

    from ..campaign import report
    from ._common import dumps

    summary = report.summarize(run)
    worst = report.worst_runs(run, run.campaign.worst)
    recording = None
    if worst:
        if not args.json:
            print(f"re-simulating the {len(worst)} worst run(s) into worst.rrd", file=sys.stderr)
        same = report.write_recording(run, worst, run.store.root / "worst.rrd")
        for w, ok in zip(worst, same, strict=True):
            w["reproduced"] = ok
        recording = "worst.rrd"
    figures = report.write_figures(run, summary, run.store.root / "figures")
    summary["command"] = _command_line(args)
    summary["worst"] = worst
    summary["files"] = {
        "runs": "runs.parquet",
        "report": "report.md",
        "recording": recording,
        "figures": [f"figures/{p.name}" for p in figures],
    }
    run.store.write_text("report.md", report.write_report(run, summary, figures, worst, recording))
    text = dumps(summary)
    json.loads(text)  # never write a document that does not parse
    run.store.write_text("summary.json", text + "\n")
    if args.json:
        print(text)
        return 0
    print(f"campaign {run.campaign.name}: {len(run.table)} runs in {run.store.root}")
    for name, entry in summary["per_controller"].items():
        f = entry["failure"]
        lo, hi = f["wilson95"]
        top = [r["key"] for r in entry["importance"]["ranking"] if r["rho"] is not None][:2]
        print(
            f"  {name}: P(fell or diverged) = {f['probability']:.3f} [{lo:.3f}, {hi:.3f}]"
            f"  most important: {', '.join(top) or '-'}"
        )
    print(f"report: {run.store.root / 'report.md'}")
    return 0
