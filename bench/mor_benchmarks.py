"""Model reduction on the standard benchmarks: DPP against balanced truncation and its peers.

    python bench/mor_benchmarks.py --out DIR

Reduces the five SLICOT benchmark models (``bench/data/``), Penzl's FOM (n = 1006), the paper's
eq. (7) controller and two unstable variants with every method of ``sbtwb_sim.reduction.reduce``
(and pyMOR's BTReductor and MTReductor when pyMOR imports), at several orders; measures the
H-infinity norm of each error, the a-priori bound where one applies and the wall time; then times
every method against n (50..2000) on random stable and on FOM-like systems. Writes
``DIR/results.json`` (one record per reduction), ``DIR/scaling.json``, ``DIR/report.md`` and PNG
figures. See ``bench/README_mor.md``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mor import report
from mor.models import SLICOT_FILES, Model, eq7, fom, load_slicot, unstable_variant
from mor.scaling import DEFAULT_SIZES, run_scaling
from mor.suite import DEFAULT_ORDERS, HSV_FLOOR, run_model

#: Orders tried on eq. (7) (n = 15, 3 poles kept): those of Table II and a few more.
EQ7_ORDERS = (4, 5, 6, 8, 10)
MODEL_NAMES = (*SLICOT_FILES, "fom", "eq7", "build-unstable", "CDplayer-unstable")


def build_models(names: list[str]) -> list[Model]:
    """The models named, in the order of :data:`MODEL_NAMES`."""
    models = []
    for name in MODEL_NAMES:
        if name not in names:
            continue
        if name in SLICOT_FILES:
            models.append(load_slicot(name))
        elif name == "fom":
            models.append(fom())
        elif name == "eq7":
            models.append(eq7())
        elif name == "build-unstable":
            models.append(unstable_variant(load_slicot("build"), rhp_pairs=1))
        elif name == "CDplayer-unstable":
            models.append(unstable_variant(load_slicot("CDplayer"), rhp_pairs=2))
    return models


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mor_benchmarks.py",
        description="Model reduction on the SLICOT benchmarks, FOM, eq. (7) and unstable "
        "variants: H-infinity errors, bounds, times, and how the time grows with n.",
    )
    parser.add_argument("--out", required=True, help="output folder (created)")
    parser.add_argument(
        "--models",
        default=",".join(MODEL_NAMES),
        help=f"comma-separated models (default: all: {','.join(MODEL_NAMES)})",
    )
    parser.add_argument("--no-pymor", action="store_true", help="leave out the pyMOR peers")
    parser.add_argument(
        "--sizes",
        default=",".join(str(n) for n in DEFAULT_SIZES),
        help="comma-separated n of the scaling runs; empty to skip scaling",
    )
    parser.add_argument(
        "--max-predicted",
        type=float,
        default=90.0,
        help="skip a scaling run whose n^3-extrapolated time passes this [s] (default 90)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns the exit code (2 for bad arguments)."""
    args = _parser().parse_args(argv)
    from sbtwb_sim.errors import InputError
    from sbtwb_sim.fileio import prepare_out_dir, write_atomic
    from sbtwb_sim.formatting import dumps

    try:
        names = [m for m in args.models.split(",") if m]
        unknown = [m for m in names if m not in MODEL_NAMES]
        if unknown or not names:
            raise InputError(
                f"unknown model (known: {', '.join(MODEL_NAMES)})",
                key="--models",
                value=",".join(unknown),
            )
        try:
            sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
        except ValueError:
            raise InputError("sizes must be integers", key="--sizes", value=args.sizes) from None
        if any(n < 20 for n in sizes):
            raise InputError("every size must be at least 20", key="--sizes", value=args.sizes)
        out = prepare_out_dir(args.out)
    except InputError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return 2

    import control
    import slycot

    # AB09AD lowers a requested order to the minimal one with a warning; orders are recorded anyway
    warnings.simplefilter("ignore", slycot.exceptions.SlycotResultWarning)
    from mor.methods import available_methods, pymor_available

    t0 = time.perf_counter()

    def log(line: str) -> None:
        print(f"[{time.perf_counter() - t0:7.1f} s] {line}", flush=True)

    methods = list(available_methods(with_pymor=not args.no_pymor))
    log(f"methods: {', '.join(methods)}")
    records: list[dict] = []
    infos: dict[str, dict] = {}
    for model in build_models(names):
        orders = EQ7_ORDERS if model.name == "eq7" else DEFAULT_ORDERS
        recs, info = run_model(model, methods, orders, log=log)
        records += recs
        infos[model.name] = report.model_info(model.name, model, info)
    suite_seconds = time.perf_counter() - t0

    scaling: list[dict] = []
    if sizes:
        log(f"scaling: n = {sizes}, order 10")
        scaling = run_scaling(methods, sizes, max_predicted=args.max_predicted, log=log)
    scaling_seconds = time.perf_counter() - t0 - suite_seconds

    log("writing results, figures and report")
    figures = report.figure_names(list(infos))
    for name, png in figures.items():
        report.plot_errors(records, name, out / png)
    if scaling:
        report.plot_scaling(scaling, out / "scaling.png")
    pymor_version = None
    if pymor_available():
        import pymor

        pymor_version = pymor.__version__
    meta = {
        "out": args.out,
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "cpus": os.cpu_count(),
        "control": control.__version__,
        "slycot": slycot.__version__,
        "pymor": pymor_version if "pymor-bt" in methods else None,
        "candidates": DEFAULT_ORDERS,
        "eq7_orders": EQ7_ORDERS,
        "hsv_floor": HSV_FLOOR,
        "suite_seconds": suite_seconds,
        "scaling_seconds": scaling_seconds,
        "total_seconds": time.perf_counter() - t0,
    }
    write_atomic(out / "results.json", dumps(records) + "\n")
    write_atomic(out / "scaling.json", dumps(scaling) + "\n")
    write_atomic(out / "report.md", report.render(records, infos, scaling, meta, figures))
    log(f"done in {meta['total_seconds']:.0f} s: {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
