"""A process pool that a Ctrl-C or a SIGTERM stops at once, without a worker's traceback.

The workers ignore SIGINT (a Ctrl-C reaches the whole process group; the main process alone
handles it), and when the block ends in an exception the queued tasks are cancelled and the
workers are terminated instead of awaited, so the command ends within a second of the signal.

This module is neutral: it imports nothing of the project.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor

__all__ = ["interruptible_pool"]


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def interruptible_pool(max_workers: int) -> Iterator[ProcessPoolExecutor]:
    """A ``ProcessPoolExecutor`` of ``max_workers`` processes (see the module docs).

    Parameters
    ----------
    max_workers : int
        Worker processes.

    Yields
    ------
    ProcessPoolExecutor
        The pool; on success it is shut down normally (waiting for its tasks).
    """
    pool = ProcessPoolExecutor(max_workers=max_workers, initializer=_ignore_sigint)
    try:
        yield pool
    except BaseException:
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            with contextlib.suppress(Exception):
                process.terminate()
        for process in processes:
            with contextlib.suppress(Exception):
                process.join(timeout=2.0)
        raise
    pool.shutdown(wait=True)
