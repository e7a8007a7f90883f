"""Run a campaign's batches: in this process, on a local process pool, or on Dask workers.

A batch is one controller on a run of consecutive unfinished samples; :func:`run_batch` is a
pure function of it (``sbtwb_sim.loop.simulate_batch`` on the batch's configurations), so the
rows do not depend on where or with what other samples it runs. The executors hand each finished
batch to a callback (which saves it) as soon as it is done, in completion order.

- ``serial``: ``workers = 1``, in this process.
- ``pool``: a ``concurrent.futures.ProcessPoolExecutor`` of ``workers`` processes, forked from
  a fork server that has imported the simulation once (they ignore SIGINT, so Ctrl-C reaches
  only the main process, which stops them). A worker that
  dies breaks the pool: :class:`WorkerLost`, and the finished batches are kept.
- ``dask``: a ``dask.distributed`` client, on a ``LocalCluster`` of ``n`` single-threaded worker
  processes or on a running scheduler at ``tcp://HOST:PORT``. Dask re-runs the batch of a worker
  that dies on another worker.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import forkserver
from typing import Any

import control
import numpy as np

from ..errors import InputError
from ..plant import BikeParameters
from ..sim.config import SimConfig

__all__ = ["Batch", "WorkerLost", "execute", "executor_for", "run_batch", "warm_up"]


class WorkerLost(RuntimeError):
    """A worker process died; the batches finished before it are saved."""


@dataclass(frozen=True)
class Batch:
    """One task: a controller on consecutive samples.

    Attributes
    ----------
    controller_index : int
        Position of the controller in the campaign.
    controller : str
        Its name.
    system : tuple
        ``(A, B, C, D, input_labels, output_labels)`` of the continuous controller
        (``control.StateSpace`` itself does not pickle).
    samples : tuple of int
        The sample indices.
    configs : tuple of SimConfig
        Their experiments.
    params : tuple of BikeParameters
        Their bicycles.
    """

    controller_index: int
    controller: str
    system: tuple[Any, ...]
    samples: tuple[int, ...]
    configs: tuple[SimConfig, ...]
    params: tuple[BikeParameters, ...]


def pack_system(system: Any) -> tuple[Any, ...]:
    """A picklable form of a ``control.StateSpace``."""
    return (
        np.asarray(system.A),
        np.asarray(system.B),
        np.asarray(system.C),
        np.asarray(system.D),
        list(system.input_labels),
        list(system.output_labels),
    )


def unpack_system(packed: tuple[Any, ...], name: str) -> Any:
    """The ``control.StateSpace`` of :func:`pack_system`."""
    A, B, C, D, inputs, outputs = packed
    return control.ss(A, B, C, D, inputs=inputs, outputs=outputs, name=name)


def run_batch(batch: Batch) -> list[dict[str, Any]]:
    """Simulate one batch; one record per sample: ``sample``, ``controller`` and the summary.

    The summary is :meth:`RunResult.summary` (the record of ``sbtwb run --json``).
    """
    # Imported here, not at the top: the fork server imports the simulation in its own process
    # while the main one draws the samples (warm_up).
    from ..loop import simulate_batch

    system = unpack_system(batch.system, batch.controller)
    results = simulate_batch(
        list(batch.configs),
        system,
        name=batch.controller,
        params=list(batch.params),
        poses=False,  # the table needs no body poses (the worst runs are simulated again)
    )
    rows = []
    for sample, result in zip(batch.samples, results, strict=True):
        row: dict[str, Any] = {"sample": sample, "controller": batch.controller}
        summary = result.summary()
        summary.pop("controller", None)
        row.update(summary)
        rows.append(row)
    return rows


def _worker_init(main_pid: int) -> None:
    """A pool worker: Ctrl-C is the main process's business, and a worker outlives it by at most
    a second (a killed main process must not leave workers simulating for nobody)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            try:
                os.kill(main_pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # pragma: no cover - a pid reused by another user
                os._exit(1)

    threading.Thread(target=watch, name="sbtwb-campaign-watch", daemon=True).start()


Callback = Callable[[Batch, list[dict[str, Any]]], None]


def _serial(batches: Sequence[Batch], done: Callback) -> None:
    for batch in batches:
        done(batch, run_batch(batch))


def _fork_server() -> Any:
    """The ``forkserver`` context, its server told to import the simulation once; each worker is
    a fork of it (no threads, no half-held locks of this process, and no per-worker import
    time)."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([__name__, "sbtwb_sim.loop"])
    return context


def executor_for(
    batches: int, workers: int = 1, dask_local: int | None = None, scheduler: str | None = None
) -> str:
    """The executor :func:`execute` uses for ``batches`` batches: ``"serial"``, ``"pool"`` or
    ``"dask"``."""
    if dask_local is not None or scheduler is not None:
        return "dask"
    return "serial" if workers <= 1 or batches <= 1 else "pool"


def warm_up(workers: int = 1, dask_local: int | None = None, scheduler: str | None = None) -> None:
    """Start the process pool's fork server now, if :func:`execute` will use one.

    The server imports the simulation in its own process, so a caller that starts it before
    drawing its samples has both done at once on two cores. Starting it is
    harmless when no pool is used in the end (a single batch runs in this process).
    """
    if executor_for(2, workers, dask_local, scheduler) != "pool":  # as if several batches
        return
    _fork_server()
    with _one_blas_thread():  # the workers inherit the server's environment
        forkserver.ensure_running()


def _pool(batches: Sequence[Batch], workers: int, done: Callback) -> None:
    context = _fork_server()
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=context,
        initializer=_worker_init,
        initargs=(os.getpid(),),
    )
    try:
        futures = {pool.submit(run_batch, b): b for b in batches}
        for future in as_completed(futures):
            try:
                rows = future.result()
            except BrokenProcessPool:
                raise WorkerLost("a worker process died") from None
            done(futures[future], rows)
    except BaseException:
        # Stop at once: cancel what has not started, end the workers (their batches are lost,
        # the finished ones are saved).
        processes = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=5)
        raise
    pool.shutdown(wait=True)


def check_scheduler(address: str, timeout_s: float = 10.0) -> None:
    """Raise InputError (key ``scheduler``) unless something listens at ``tcp://HOST:PORT``."""
    host, _, port = address.removeprefix("tcp://").rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except (OSError, ValueError) as exc:
        raise InputError(
            f"cannot reach the Dask scheduler ({exc})", key="scheduler", value=address
        ) from None


def _dask(
    batches: Sequence[Batch], done: Callback, *, local: int | None, scheduler: str | None
) -> None:
    from distributed import Client, LocalCluster  # optional: only Dask runs need it
    from distributed import as_completed as dask_completed

    cluster = None
    if local is not None:
        cluster = LocalCluster(
            n_workers=local,
            host="127.0.0.1",
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
    else:
        check_scheduler(str(scheduler))
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(
                f"cannot reach the Dask scheduler ({exc})", key="scheduler", value=scheduler
            ) from None
    try:
        futures = [client.submit(run_batch, b, pure=False) for b in batches]
        owner = {f.key: b for f, b in zip(futures, batches, strict=True)}
        for future in dask_completed(futures):
            done(owner[future.key], future.result())
            future.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def execute(
    batches: Sequence[Batch],
    done: Callback,
    *,
    workers: int = 1,
    dask_local: int | None = None,
    scheduler: str | None = None,
) -> str:
    """Run every batch, calling ``done(batch, rows)`` as each one finishes.

    The batches are handed out largest first (in their given order among equals), so that the
    short last batch of each controller fills the end of the run instead of leaving a worker
    idle while another finishes a full batch. The rows do not depend on the order.

    Returns the executor's name (``"serial"``, ``"pool"`` or ``"dask"``).

    Raises
    ------
    WorkerLost
        A process-pool worker died.
    KeyboardInterrupt
        Ctrl-C; the workers are stopped first.
    """
    batches = sorted(batches, key=lambda b: -len(b.samples))  # stable: grid order among equals
    executor = executor_for(len(batches), workers, dask_local, scheduler)
    if executor == "serial":
        _serial(batches, done)
        return executor
    with _one_blas_thread():
        if executor == "dask":
            _dask(batches, done, local=dask_local, scheduler=scheduler)
        else:
            _pool(batches, min(workers, len(batches)), done)
    return executor


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Worker processes started inside inherit one BLAS/OpenMP thread each.

    The loop's small matrix products gain nothing from BLAS threads, and with one worker per core
    extra threads only contend (see bench/README.md, the loop benchmark). A variable the user
    set is kept.
    """
    names = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {n: os.environ.get(n) for n in names}
    for n in names:
        os.environ.setdefault(n, "1")
    try:
        yield
    finally:
        for n, value in saved.items():
            if value is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = value
