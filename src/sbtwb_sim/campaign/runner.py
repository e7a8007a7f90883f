"""Run a campaign end to end: draw, plan the unfinished batches, execute, save, assemble.

Nothing is simulated before every sample has been checked (:func:`sampling.draw`) and the output
folder prepared; each finished batch is saved at once (:class:`store.Store`), so an interruption
loses at most the batches in flight, and ``resume=True`` computes only the missing
(controller, sample) pairs. The assembled table is the same whatever the number of workers, the
batch size, the executor or the interruptions, except the ``wall_s`` column (wall time).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import controllers as controller_files
from ..errors import InputError
from .execute import Batch, execute, executor_for, pack_system, warm_up
from .sampling import Samples, draw
from .spec import Campaign
from .store import Store, fingerprint

__all__ = ["CampaignRun", "plan", "run_campaign"]


@dataclass
class CampaignRun:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    campaign : Campaign
        The campaign.
    store : Store
        Its output folder.
    samples : Samples
        The drawn samples.
    systems : list of (str, control.StateSpace)
        The controllers.
    table : pyarrow.Table
        ``runs.parquet``.
    executor : str
        ``"serial"``, ``"pool"``, ``"dask"`` (or ``"none"`` when everything was done already).
    computed, reused : int
        Runs simulated now, runs taken from an earlier (interrupted) invocation.
    wall_s : float
        Wall time of the execution [s].
    workers : int
        Worker processes (0: a remote Dask cluster's).
    invocations : list of dict
        Every invocation on this folder (the interrupted ones and this one): runs computed,
        executor, workers, wall time [s].
    """

    campaign: Campaign
    store: Store
    samples: Samples
    systems: list[tuple[str, Any]]
    table: Any
    executor: str
    computed: int
    reused: int
    wall_s: float
    workers: int
    invocations: list[dict[str, Any]]


def _manifest(campaign: Campaign, n: int, systems: Sequence[tuple[str, Any]]) -> dict[str, Any]:
    parts: list[bytes | str] = [campaign.text, campaign.scenario.text, str(n)]
    for name, system in systems:
        parts.append(name)
        for m in pack_system(system)[:4]:
            parts.append(m.tobytes())
    if campaign.scenario.params is not None:
        parts.append(repr(campaign.scenario.params))
    if campaign.from_params is not None:  # the intervals are not in the campaign's text
        parts.append(repr(campaign.distributions))
    return {
        "campaign": campaign.name,
        "file": campaign.file,
        "samples": n,
        "sampler": campaign.sampler,
        "seed": campaign.seed,
        "controllers": [name for name, _ in systems],
        "keys": list(campaign.keys),
        "fingerprint": fingerprint(parts),
    }


def plan(
    samples: Samples,
    systems: Sequence[tuple[str, Any]],
    finished: set[tuple[str, int]],
    batch_size: int,
) -> list[Batch]:
    """The batches of the unfinished runs.

    The batches are a fixed grid, ``[k B, (k + 1) B)`` per controller, whatever is finished: a
    batch is saved whole or not at all, so a resumed campaign runs exactly the batches an
    uninterrupted one would have run (the same bicycles side by side in the kernel).
    """
    per_controller: list[list[Batch]] = []
    for ci, (name, system) in enumerate(systems):
        packed = pack_system(system)
        chunks = []
        for start in range(0, len(samples), batch_size):
            todo = [
                i
                for i in range(start, min(start + batch_size, len(samples)))
                if (name, i) not in finished
            ]
            if todo:
                chunks.append(todo)
        per_controller.append(
            [
                Batch(
                    ci,
                    name,
                    packed,
                    tuple(chunk),
                    tuple(samples.configs[i] for i in chunk),
                    tuple(samples.params[i] for i in chunk),
                )
                for chunk in chunks
            ]
        )
    # Interleave the controllers, so that a partial campaign has some of each.
    out = []
    for j in range(max((len(b) for b in per_controller), default=0)):
        out.extend(b[j] for b in per_controller if j < len(b))
    return out


def run_campaign(
    campaign: Campaign,
    out: str | Path,
    *,
    samples: int | None = None,
    workers: int = 1,
    dask_local: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    batch_size: int | None = None,
    on_plan: Callable[[int, int], None] | None = None,
    on_batch: Callable[[int], None] | None = None,
) -> CampaignRun:
    """Run (or resume) a campaign into ``out``; returns what was done.

    Parameters
    ----------
    campaign : Campaign
        The parsed file.
    out : path
        The output folder.
    samples : int, optional
        Overrides the file's sample count.
    workers : int
        Local processes (1: in this process).
    dask_local, scheduler : optional
        Run on a Dask LocalCluster of that many workers, or on the scheduler at that address.
    resume : bool
        Continue the campaign already in ``out``.
    batch_size : int, optional
        Overrides the file's batch size. A resumed campaign keeps the batch size of its first
        invocation (a different one is an InputError).
    on_plan : callable, optional
        ``on_plan(total_runs, runs_already_done)`` once before executing.
    on_batch : callable, optional
        ``on_batch(runs)`` after each saved batch.

    Raises
    ------
    InputError
        Bad samples, an unwritable or foreign ``out``.
    WorkerLost, KeyboardInterrupt
        The campaign stopped; the finished batches are saved (continue with ``resume=True``).
    """
    if resume:
        Store(out).check_resumable()
    n = campaign.samples if samples is None else samples
    warm_up(workers, dask_local, scheduler)  # the pool's imports run while the samples are drawn
    drawn = draw(campaign, n)
    systems = [(c.name, controller_files.load(c.entry)) for c in campaign.controllers]
    store = Store(out)
    manifest = _manifest(campaign, n, systems)
    manifest["batch_size"] = batch_size or campaign.batch_size
    manifest["batch_size"] = _prepare(store, manifest, drawn, resume, batch_size, out)
    finished = store.finished() if resume else set()
    names = {name for name, _ in systems}
    finished = {(c, i) for c, i in finished if c in names and i < n}
    batches = plan(drawn, systems, finished, manifest["batch_size"])
    if on_plan is not None:
        on_plan(n * len(systems), len(finished))
    used = dask_local if dask_local is not None else (0 if scheduler else workers)
    executor, wall, invocations = _execute(
        store, batches, used, on_batch, workers=workers, dask_local=dask_local, scheduler=scheduler
    )
    table = store.assemble([name for name, _ in systems], drawn.values)
    computed = sum(len(b.samples) for b in batches)
    return CampaignRun(
        campaign,
        store,
        drawn,
        systems,
        table,
        executor,
        computed,
        len(finished),
        wall,
        used,
        invocations,
    )


def _prepare(
    store: Store,
    manifest: dict[str, Any],
    drawn: Samples,
    resume: bool,
    batch_size: int | None,
    out: str | Path,
) -> int:
    """Prepare the output folder; return the batch size (a resumed campaign keeps the one of
    its first invocation)."""
    existing = store.prepare(manifest, drawn.values, resume=resume)
    if existing is None:
        return manifest["batch_size"]
    kept = int(existing.get("batch_size", manifest["batch_size"]))
    if batch_size is not None and batch_size != kept:
        raise InputError(
            f"differs from the batch size {kept} of the campaign in {out}: a resumed "
            "campaign keeps its batches",
            key="batch_size",
            value=batch_size,
        )
    return kept


def _execute(
    store: Store,
    batches: list[Batch],
    used: int,
    on_batch: Callable[[int], None] | None,
    *,
    workers: int,
    dask_local: int | None,
    scheduler: str | None,
) -> tuple[str, float, list[dict[str, Any]]]:
    """Run the batches, saving each as it finishes, and record the invocation (also when it is
    stopped); returns the executor, the wall time [s] and every invocation of the folder."""
    saved = [0]

    def done(batch: Batch, rows: list[dict[str, Any]]) -> None:
        store.write_batch(batch.controller_index, rows)
        saved[0] += len(rows)
        if on_batch is not None:
            on_batch(len(rows))

    t0 = time.perf_counter()
    executor = "none"
    record: dict[str, Any] = {"executor": executor, "workers": used}
    try:
        if batches:
            executor = execute(
                batches, done, workers=workers, dask_local=dask_local, scheduler=scheduler
            )
    except BaseException:
        record.update(computed_runs=saved[0], wall_s=time.perf_counter() - t0, stopped=True)
        record["executor"] = executor_for(len(batches), workers, dask_local, scheduler)
        store.add_invocation(record)
        raise
    wall = time.perf_counter() - t0
    record.update(executor=executor, computed_runs=saved[0], wall_s=wall)
    if batches:
        invocations = store.add_invocation(record)
    else:  # nothing left to compute: the report is only written again
        invocations = (store.read_manifest() or {}).get("invocations", [])
    return executor, wall, invocations
