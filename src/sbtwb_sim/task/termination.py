"""When the runs of a batch end, and how: the end of the experiment, a fall, a divergence.

A run ends after its last sample, when ``|theta|`` passes its fall limit at a sample (``fell``),
or when the loop finds it diverged (a non-finite tilt or command, a voltage the physics calls
bad, an instability warning of the physics: ``diverged``, with the reason). :class:`Termination`
keeps which runs of a batch still go on and each one's :class:`RunEnd`; the loop asks it and
tells it, the physics of a finished run is the loop's business.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["RunEnd", "Termination"]


@dataclass
class RunEnd:
    """How one run ended.

    Attributes
    ----------
    count : int
        Samples recorded.
    steps : int
        Loop periods the physics was stepped for this run.
    fell, diverged : bool
        The run stopped on a fall, or on a divergence (``reason`` says which).
    reason : str
        What diverged.
    """

    count: int = 0
    steps: int = 0
    fell: bool = False
    diverged: bool = False
    reason: str = ""


class Termination:
    """Which runs of a batch go on (``running``), and how each one ended (``ends``).

    Parameters
    ----------
    last_samples : sequence of int
        Each run's last sample index.
    fall_limits_rad : ndarray
        Each run's fall limit on ``|theta|`` [rad].
    """

    def __init__(self, last_samples: Sequence[int], fall_limits_rad: np.ndarray) -> None:
        size = len(last_samples)
        self.ends = [RunEnd() for _ in range(size)]
        self.running = np.ones(size, dtype=bool)
        self.all_running = True
        self.last = np.array(last_samples)
        self.next_end = int(np.min(self.last))
        self.fall = fall_limits_rad
        self.fall_min = float(np.min(fall_limits_rad))
        self.fall_sq = self.fall_min**2  # a sum of theta^2 below this: nobody fell

    def end(self, rows: np.ndarray, count: int, steps: int) -> None:
        """End these runs: ``count`` samples recorded, ``steps`` periods stepped."""
        running = self.running
        for i in np.flatnonzero(rows & running):
            self.ends[i].count, self.ends[i].steps = count, steps
        running[rows] = False
        self.all_running = False
        if running.any():
            self.next_end = int(np.min(self.last[running]))

    def diverge(self, rows: np.ndarray, reason: str) -> None:
        """Mark these runs (those still going) diverged, for ``reason``."""
        for i in np.flatnonzero(rows & self.running):
            self.ends[i].diverged, self.ends[i].reason = True, reason

    def fallen(self, tilt_rad: np.ndarray) -> np.ndarray | None:
        """The runs still going whose ``|theta|`` passed their fall limit (marked ``fell``), or
        None."""
        abs_tilt = np.abs(tilt_rad)
        if abs_tilt.max() > self.fall_min:
            over = self.running & ~(abs_tilt <= self.fall)
            if over.any():
                for i in np.flatnonzero(over):
                    self.ends[i].fell = True
                return over
        return None

    def due(self, k: int) -> np.ndarray:
        """The runs still going whose last sample is ``k``."""
        return self.running & (self.last == k)

    def suspects(self, owner: int) -> np.ndarray:
        """The run ``owner`` if it goes on, else every run still going (a fault nobody owns)."""
        rows = np.zeros(self.running.size, dtype=bool)
        if 0 <= owner < rows.size and self.running[owner]:
            rows[owner] = True
        else:
            rows = self.running.copy()
        return rows

    def interrupt(self, recorded: int) -> None:
        """The runs still going stop where they are: ``recorded`` samples."""
        for i in np.flatnonzero(self.running):
            self.ends[i].count, self.ends[i].steps = recorded, max(recorded - 1, 0)

    def late_divergence(self, owner: int, reason: str) -> None:
        """A fault found after the loop: the run ``owner`` (every run when nobody owns it)
        diverged, unless it already fell or diverged."""
        targets = [self.ends[owner]] if 0 <= owner < len(self.ends) else self.ends
        for end in targets:
            if not end.diverged and not end.fell:
                end.diverged, end.reason = True, reason

    def explain(self, detail: str) -> None:
        """Add ``detail`` to the reason of every diverged run."""
        for end in self.ends:
            if end.diverged:
                end.reason += f" ({detail.strip()})"
