"""``sbtwb run SCENARIO``: run a scenario headless, one table row (or JSON record) per run."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import InputError, command_options

if TYPE_CHECKING:
    import control

    from ..sim.scenario import Scenario, Variant
    from ..task.result import RunResult

ORDER = 30

_RECORDING_OPTIONS = {"path": "--rrd", "spawn": "--spawn"}
"""The recording's parameters (``recording.check_writable``, ``check_viewer``) as options."""

__all__ = ["ORDER", "Job", "format_table", "records", "register", "resolve_controllers", "run_jobs"]


@dataclass(frozen=True)
class Job:
    """One run of a scenario: a variant (sweep value) with a controller.

    Attributes
    ----------
    variant : Variant
        The configuration.
    controller : str
        The controller's display name.
    system : control.StateSpace
        The continuous-time controller.
    name : str
        The run's unique name (the controller, plus ``@key=value`` in a sweep).
    implementation : object, optional
        A controller implementation for the loop's seam (``--controller-c``: a compiled C
        controller); ``system`` is then None.
    """

    variant: Variant
    controller: str
    system: control.StateSpace | None
    name: str
    implementation: Any = None


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    parser = subparsers.add_parser(
        "run",
        help="run a scenario headless: outcome, tilt, voltage, energy per controller",
        description=(
            "Run a scenario file (scenarios/README.md) on the MuJoCo bicycle, headless, once per "
            "controller and sweep value. Prints one table row per run: outcome ('interrupted' "
            'for a run cut short by Ctrl-C; its JSON record has "interrupted": true), max |theta| '
            "(deg), settling time (s, from the last push, wind change or load change), max |U| "
            "(V), share of samples at the supply limit, final "
            "flywheel speed (rad/s), energy drawn from the supply (J), wall time of the simulation "
            "loop (s). "
            "Exit code 0 whatever the outcome, 2 for bad input, 130 when interrupted (what was "
            "simulated is still printed and recorded)."
        ),
    )
    parser.add_argument(
        "scenario", metavar="SCENARIO", help="a name from scenarios/ or a path to a scenario file"
    )
    parser.add_argument(
        "--controller",
        action="append",
        metavar="NAME",
        help="a controller name from controllers/ or a path to a controller file; repeat for "
        "several; replaces the scenario's own list",
    )
    parser.add_argument(
        "--controller-c",
        action="append",
        metavar="FILE.c",
        help="a controller exported by 'sbtwb export' (DIR/IDENT.c, with DIR/IDENT.h beside it), "
        "compiled with cc into a temporary folder and run in the loop through ctypes, inside its "
        "own clamp (+-IDENT_SUPPLY_V); repeat for several; replaces the scenario's list "
        "(together with any --controller)",
    )
    parser.add_argument(
        "--seed", type=int, metavar="N", help="seed of the random draws (overrides the file's)"
    )
    parser.add_argument(
        "--json", action="store_true", help="print JSON {scenario, runs: [...]} instead of a table"
    )
    from ._common import add_loop_options

    add_loop_options(parser, scenario=True)
    parser.add_argument(
        "--params",
        metavar="FILE",
        help="a parameter file (TOML, [bike] table; e.g. the output of 'sbtwb identify') that "
        "replaces the scenario's [scenario] params; the scenario's own [bike] keys still override",
    )
    parser.add_argument(
        "--log-csv",
        metavar="PATH",
        help="also write the run's log (docs/identify.md: time, voltage, raw gyro, accelerometer, "
        "encoder, current) to PATH, as Parquet when PATH ends in .parquet; needs a single run",
    )
    parser.add_argument("--rrd", metavar="PATH", help="also write a Rerun recording to PATH")
    parser.add_argument(
        "--spawn",
        action="store_true",
        help="also open the Rerun viewer on the recording (with --rrd; needs a display and the "
        "'rerun' executable, checked before any simulation)",
    )
    parser.set_defaults(run=_run)


def resolve_controllers(
    scenario: Scenario, override: Sequence[str] | None
) -> list[tuple[str, control.StateSpace]]:
    """Load the controllers of a run: ``--controller`` entries if given, else the scenario's.

    Returns ``(display name, system)`` pairs; names are made unique. Raises InputError for an
    unknown name or a bad file (naming the scenario file for entries that come from it).
    """
    from .. import controllers

    entries = list(override) if override else list(scenario.controllers)
    out: list[tuple[str, control.StateSpace]] = []
    seen: dict[str, int] = {}
    for i, entry in enumerate(entries):
        try:
            spec = controllers.load_spec(entry)
        except InputError as exc:
            if exc.file is not None:  # the controller file itself is bad: its own message,
                raise  # file and key as `sbtwb analyze FILE` gives them
            if override:
                raise InputError(exc.message, key="--controller", value=entry) from None
            raise InputError(
                exc.message,
                file=str(scenario.path) if scenario.path else None,
                key=f"scenario.controllers.{i}",
                value=entry,
            ) from None
        name = spec.name
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name}#{seen[name]}"
        out.append((name, spec.system))
    return out


def resolve_c_controllers(scenario: Scenario, paths: Sequence[str]) -> list[tuple[str, Any]]:
    """Compile ``--controller-c`` files (:class:`sbtwb_sim.export.CompiledController`).

    Returns ``(display name, implementation)`` pairs, the name ``IDENT (C)`` (``IDENT (C)#2``
    for a second file of the same IDENT, as ``--controller`` names repeats). Raises InputError
    when a file does not compile, or was exported for another loop rate, discretisation or
    anti-windup than the scenario's (the run would not be the scenario's controller).
    """
    from ..export import CompiledController

    out: list[tuple[str, Any]] = []
    seen: dict[str, int] = {}
    for path in paths:
        impl = CompiledController(path, key="--controller-c")
        for variant in scenario.variants:
            cfg = variant.config.loop
            for what, got, want in (
                ("loop rate [Hz]", impl.rate_hz, float(cfg.loop_rate_hz)),
                ("discretization", impl.discretization, cfg.discretization),
                ("anti_windup", impl.anti_windup, cfg.anti_windup),
            ):
                if got != want:
                    raise InputError(
                        f"exported with {what} {got!r}, the scenario runs {want!r}",
                        key="--controller-c",
                        value=str(path),
                    )
        supplies = [v.config.loop.supply_v for v in scenario.variants]
        if any(v is None or v > impl.supply_v for v in supplies):
            print(
                f"sbtwb: {path} clamps to +-{impl.supply_v:g} V (its {impl.ident}_SUPPLY_V): "
                f"run with a {impl.supply_v:g} V supply",
                file=sys.stderr,
            )
        name = f"{impl.ident} (C)"
        seen[name] = seen.get(name, 0) + 1
        out.append((name if seen[name] == 1 else f"{name}#{seen[name]}", impl))
    return out


def make_jobs(
    scenario: Scenario,
    systems: Sequence[tuple[str, control.StateSpace]],
    implementations: Sequence[tuple[str, Any]] = (),
) -> list[Job]:
    """Every (variant, controller) pair, sweep value outermost."""
    jobs = []
    for variant in scenario.variants:
        for name, system in systems:
            label = f"{name}@{variant.label}" if variant.label else name
            jobs.append(Job(variant, name, system, label))
        for name, impl in implementations:
            label = f"{name}@{variant.label}" if variant.label else name
            jobs.append(Job(_own_clamp(variant, impl.supply_v), name, None, label, impl))
    return jobs


def _own_clamp(variant: Variant, code_supply_v: float) -> Variant:
    """The variant whose supply is the smaller of its own and the exported code's clamp [V].

    The exported code never commands more than ``+-IDENT_SUPPLY_V``: the loop runs what the
    microcontroller would run (the bounds it hands the code, the held command of a delayed
    loop, the saturation share and the drift limit all see the smaller supply).
    """
    from dataclasses import replace

    loop = variant.config.loop
    if loop.supply_v is not None and loop.supply_v <= code_supply_v:
        return variant
    config = replace(variant.config, loop=replace(loop, supply_v=float(code_supply_v)))
    return replace(variant, config=config)


class _Progress:
    """Progress lines on stderr: one per run, plus one per ~2 s of wall time in long runs."""

    def __init__(self, total: int, quiet: bool = False) -> None:
        self.total = total
        self.quiet = quiet
        self._last = 0.0

    def start(self, index: int, job: Job) -> Callable[[float], None]:
        self._last = time.perf_counter()

        def report(value: float) -> None:
            now = time.perf_counter()
            if self.quiet or now - self._last < 2.0:
                return
            self._last = now
            # simulate() reports the fraction of the run done (0..1)
            print(f"  {job.name}: {100 * value:.0f} %", file=sys.stderr, flush=True)

        if not self.quiet:
            print(f"[{index + 1}/{self.total}] {job.name} ...", file=sys.stderr, flush=True)
        return report

    def done(self, job: Job, result: RunResult) -> None:
        if not self.quiet:
            print(
                f"  {job.name}: {result.outcome} ({result.wall_s:.2f} s wall)",
                file=sys.stderr,
                flush=True,
            )


def run_jobs(
    scenario: Scenario, jobs: Sequence[Job], *, quiet: bool = False
) -> tuple[list[tuple[Job, RunResult]], bool]:
    """Simulate the jobs in order.

    Returns the (job, result) pairs and whether a Ctrl-C cut the list short (the interrupted
    run's partial result is then the last pair).
    """
    from ..loop import SimulationInterrupted, simulate

    progress = _Progress(len(jobs), quiet)
    done: list[tuple[Job, RunResult]] = []
    for index, job in enumerate(jobs):
        report = progress.start(index, job)
        try:
            extra = {} if job.implementation is None else {"implementation": job.implementation}
            if scenario.excitation is not None and job.implementation is None:
                extra = {"implementation": _excited(scenario, job)}
            result = simulate(
                job.variant.config,
                job.system,
                name=job.name,
                params=scenario.params,
                progress=report,
                **extra,
            )
        except SimulationInterrupted as exc:
            if exc.partial is not None:
                done.append((job, exc.partial))
            return done, True
        except KeyboardInterrupt:
            return done, True
        progress.done(job, result)
        done.append((job, result))
    return done, False


def _excited(scenario: Scenario, job: Job) -> Any:
    """The job's controller with the scenario's excitation added (``sim.excitation``)."""
    from ..sim.config import loop_timing
    from ..sim.excitation import ExcitedController

    config = job.variant.config
    assert scenario.excitation is not None and job.system is not None
    return ExcitedController(job.system, config.loop, scenario.excitation, loop_timing(config)[2])


def _check_log_target(args: argparse.Namespace, jobs: Sequence[Job]) -> None:
    """``--log-csv``: one run of a loggable configuration, a writable path (before any run)."""
    from ..fileio import check_file_target
    from ..ident.simlog import check_loggable

    if len(jobs) != 1:
        raise InputError(
            f"logs a single run, the scenario makes {len(jobs)} (choose one --controller)",
            key="--log-csv",
        )
    with command_options({"log_csv": "--log-csv"}):
        check_loggable(jobs[0].variant.config)
    check_file_target(args.log_csv, "--log-csv")


def _write_log(args: argparse.Namespace, scenario: Scenario, done: Sequence) -> None:
    from ..ident.logfile import write_log
    from ..ident.simlog import run_log

    if not done:
        return
    job, result = done[0]
    with command_options({"log_csv": "--log-csv"}):
        write_log(run_log(result, job.variant.config, scenario.params), args.log_csv)
    print(f"log written to {args.log_csv}", file=sys.stderr)


def records(done: Sequence[tuple[Job, RunResult]]) -> list[dict[str, Any]]:
    """The JSON records: ``RunResult.summary()`` (+ ``sweep_key``/``sweep_value`` in a sweep);
    the outcome of a run cut short by Ctrl-C is ``interrupted``."""
    out = []
    for job, result in done:
        record = result.summary()
        record["controller"] = job.controller
        if result.interrupted:  # as the table says: the run was not finished, not judged whole
            record["outcome"] = "interrupted"
        if job.variant.sweep_key is not None:
            record["sweep_key"] = job.variant.sweep_key
            record["sweep_value"] = job.variant.sweep_value
        out.append(record)
    return out


def _num(value: float | None, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(value, fmt)


_SURVIVED = ("balanced", "drifting", "upright")


def _fault_lines(done: Sequence[tuple[Job, RunResult]]) -> list[str]:
    """The faults of the runs (``[[faults]]``, as their events name them) and who survived."""
    from ..sim.config import FAULT_KINDS

    faults = {(e.time_s, e.message) for _, r in done for e in r.events if e.kind in FAULT_KINDS}
    if not faults:
        return []
    kept = [j.controller for j, r in done if r.outcome in _SURVIVED and not r.interrupted]
    lost = [j.controller for j, r in done if r.outcome not in _SURVIVED]
    named = "; ".join(f"{m} at {t:.3f} s" for t, m in sorted(faults))
    return [
        f"faults: {named}",
        f"survived (balanced, drifting or upright): {', '.join(kept) or 'none'}; "
        f"lost: {', '.join(lost) or 'none'}",
    ]


def format_table(scenario: Scenario, done: Sequence[tuple[Job, RunResult]]) -> str:
    """The human-readable table of the runs (plain text, one row per run)."""
    sweep = scenario.sweep_key
    head = ["controller"]
    if sweep is not None:
        head.append(sweep)
    head += [
        "outcome",
        "max|theta| deg",
        "settling s",
        "max|U| V",
        "saturated",
        "final wheel rad/s",
        "energy J",
        "mean W",
        "peak A",
        "wall s",
    ]
    rows = []
    for job, r in done:
        row = [job.controller]
        if sweep is not None:
            row.append(str(job.variant.sweep_value))
        row += [
            "interrupted" if r.interrupted else r.outcome,
            _num(r.max_abs_tilt_deg, ".3f"),
            _num(r.settling_time_s, ".3f"),
            _num(r.max_abs_voltage_v, ".2f"),
            f"{100 * r.saturated_fraction:.1f} %",
            _num(r.final_wheel_speed_rad_s, ".2f"),
            _num(r.energy_j, ".3f"),
            _num(r.mean_power_w, ".2f"),
            _num(r.peak_current_a, ".2f"),
            _num(r.wall_s, ".3f"),
        ]
        rows.append(row)
    widths = [
        max(len(h), *(len(row[i]) for row in rows)) if rows else len(h) for i, h in enumerate(head)
    ]
    lines = [f"scenario {scenario.name}: {scenario.description}".rstrip(": ")]

    def fmt(cells: Sequence[str]) -> str:
        return "  ".join(
            c.ljust(w) if i < (2 if sweep else 1) + 1 else c.rjust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        )

    lines.append(fmt(head))
    lines.append("  ".join("-" * w for w in widths))
    lines.extend(fmt(row) for row in rows)
    lines.extend(_fault_lines(done))
    for job, r in done:
        if r.interrupted:
            end = float(r.time_s[-1]) if len(r.time_s) else 0.0
            lines.append(
                f"interrupted: {job.name} stopped at t = {end:.3f} s; what was simulated is "
                f"judged {r.outcome}"
            )
    return "\n".join(lines)


def _recording_module() -> Any:
    try:
        from .. import recording
    except ImportError:
        raise InputError("recording not available in this installation", key="--rrd") from None
    return recording


def apply_loop_options(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the command line's loop options (``--anti-windup``,
    ``--current-limit-a``) applied to its configuration and every variant's."""
    from dataclasses import replace

    from ._common import loop_changes

    changes = loop_changes(args)
    if not changes:
        return scenario
    return scenario.with_configs(lambda c: replace(c, loop=replace(c.loop, **changes)))


def _run(args: argparse.Namespace) -> int:
    if args.seed is not None:  # its range, before the scenario (and the numerical libraries) load
        from ..sim.config import SEED_KEY

        SEED_KEY.check(args.seed, "--seed")
    from ..formatting import dumps
    from ..sim.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.params:
        from ..sim.override import with_params_file

        scenario = with_params_file(scenario, args.params)
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    scenario = apply_loop_options(scenario, args)
    if args.spawn and not args.rrd:
        raise InputError("needs --rrd PATH (the recording the viewer opens)", key="--spawn")
    compiled = []
    if args.controller_c:
        if args.rrd:
            raise InputError(
                "a compiled controller (--controller-c) cannot be recorded yet", key="--rrd"
            )
        compiled = resolve_c_controllers(scenario, args.controller_c)
    systems = (
        resolve_controllers(scenario, args.controller) if not compiled or args.controller else []
    )
    recording = None
    if args.rrd:
        recording = _recording_module()
        with command_options(_RECORDING_OPTIONS):
            recording.check_writable(args.rrd)  # before any simulation
            if args.spawn:
                recording.check_viewer()
    jobs = make_jobs(scenario, systems, compiled)
    if args.log_csv:
        _check_log_target(args, jobs)

    done, interrupted = run_jobs(scenario, jobs)
    if args.log_csv:
        _write_log(args, scenario, done)
    if recording is not None:
        from ..physics.registry import model_kind
        from ..plant import bike_or_default

        with command_options(_RECORDING_OPTIONS):
            recording.write_recording(
                args.rrd,
                scenario,
                [r for _, r in done],
                spawn=args.spawn,
                model=model_kind(scenario.config.loop.model).picture(
                    bike_or_default(scenario.params), scenario.config
                ),
                configs=[job.variant.config for job, _ in done],
                controllers=[job.system for job, _ in done],
            )
        print(f"recording written to {args.rrd}", file=sys.stderr)
    if args.json:
        doc: dict[str, Any] = {"scenario": scenario.name, "runs": records(done)}
        if interrupted:
            doc["interrupted"] = True
        print(dumps(doc))
    else:
        print(format_table(scenario, done))
    if interrupted:
        print(f"sbtwb: interrupted after {len(done)} of {len(jobs)} run(s)", file=sys.stderr)
        return 130
    return 0
