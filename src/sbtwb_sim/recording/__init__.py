"""Rerun recordings of simulated runs: time series, events, the 3D bicycle, a default layout.

:func:`write_recording` writes a scenario's runs into one ``.rrd`` file (open it with
``rerun PATH``); :class:`RecordingWriter` does the same run by run, so that an interrupted
session keeps what it has; :func:`check_writable` validates the path and :func:`check_viewer`
the viewer (``spawn=True``) before any simulation.
The entity paths are listed in :class:`~sbtwb_sim.recording.naming.Entities`, and
:mod:`sbtwb_sim.recording.readback` reads a recording back.
"""

from __future__ import annotations

from .naming import Entities
from .writer import (
    APPLICATION_ID,
    RecordingWriter,
    check_viewer,
    check_writable,
    write_recording,
)

__all__ = [
    "APPLICATION_ID",
    "Entities",
    "RecordingWriter",
    "check_viewer",
    "check_writable",
    "write_recording",
]
