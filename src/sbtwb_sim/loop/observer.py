"""What watches a run from outside: progress, about a hundred reports per batch."""

from __future__ import annotations

import os
from collections.abc import Callable

from ..testpoints import ENV, reached

__all__ = ["Progress"]


class Progress:
    """Calls ``callback`` with the fraction done (0..1) about a hundred times, then with 1.

    The loop calls :meth:`sample` when sample k reaches :attr:`next_sample` (never without a
    callback) and :meth:`finished` at the end of a completed run.

    Parameters
    ----------
    callback : callable or None
        The progress callback.
    samples : int
        The loop's samples.
    """

    def __init__(self, callback: Callable[[float], None] | None, samples: int) -> None:
        self.callback = callback
        self.samples = samples
        self.every = max(1, (samples - 1) // 100)
        self.next_sample = self.every if callback is not None else samples + 1
        if os.environ.get(ENV, "").startswith("simulating"):  # the interrupt tests' point
            self.next_sample = min(self.next_sample, self.every)

    def sample(self, k: int) -> None:
        """Report sample k."""
        reached("simulating")
        if self.callback is None:
            self.next_sample = self.samples + 1
            return
        self.callback(k / (self.samples - 1))
        self.next_sample += self.every

    def finished(self) -> None:
        """Report the end."""
        if self.callback is not None:
            self.callback(1.0)
