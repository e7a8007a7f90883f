"""Robustness campaigns: many uncertain bicycles, sampled, simulated in batches, summarised.

A campaign file (``campaigns/README.md``) is parsed by :mod:`.spec`, its samples drawn by
:mod:`.sampling`, its batches run by :mod:`.execute` (this process, a process pool or Dask) and
saved one by one by :mod:`.store`; :mod:`.runner` ties these together and :mod:`.report` writes
``summary.json``, ``report.md``, the figures and the recording of the worst runs, with the
statistics of :mod:`.stats`. ``sbtwb campaign`` is the command.
"""

from __future__ import annotations

from .spec import Campaign, Distribution, load_campaign

__all__ = ["Campaign", "Distribution", "load_campaign"]
