"""Read a recording back with the Rerun SDK (``rerun.chunk.RrdReader``, rerun-sdk 0.46).

A small layer over the chunk API, for tests and for scripts that post-process a recording:
:func:`load` materialises the recording store (and the blueprint store) of a file,
:func:`entity_paths` lists what it holds, :func:`scalars` returns one time series as arrays,
:func:`component` the values of any component.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

__all__ = ["Recording", "component", "entity_paths", "load", "scalars", "times"]


@dataclass
class Recording:
    """The chunks of a ``.rrd`` file, by entity path.

    Attributes
    ----------
    path : Path
        The file.
    chunks : dict
        ``{entity path: [rerun.chunk.Chunk, ...]}`` of the recording store.
    blueprint_chunks : dict
        The same for the (first) blueprint store; empty if the file has none.
    application_id, recording_id : str
        The recording store's ids.
    """

    path: Path
    chunks: dict[str, list] = field(default_factory=dict)
    blueprint_chunks: dict[str, list] = field(default_factory=dict)
    application_id: str = ""
    recording_id: str = ""


def _group(stream) -> dict[str, list]:
    out: dict[str, list] = {}
    for chunk in stream:
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def load(path: str | Path) -> Recording:
    """Read every chunk of a ``.rrd`` file (``RrdReader(path).stream()``)."""
    reader = RrdReader(path)
    stores = reader.recordings()
    if not stores:
        raise ValueError(f"{path}: no recording store")
    recording = Recording(
        Path(path), application_id=stores[0].application_id, recording_id=stores[0].recording_id
    )
    recording.chunks = _group(reader.stream(store=stores[0]))
    blueprints = reader.blueprints()
    if blueprints:
        recording.blueprint_chunks = _group(reader.stream(store=blueprints[0]))
    return recording


def entity_paths(recording: Recording) -> set[str]:
    """Every entity path of the recording store."""
    return set(recording.chunks)


def component(
    recording: Recording, entity: str, name: str, *, timeline: str | None = "sim_time"
) -> tuple[np.ndarray | None, list]:
    """All rows of one component of an entity, in time order.

    Parameters
    ----------
    recording : Recording
        From :func:`load`.
    entity : str
        Entity path.
    name : str
        Column name, ``"Archetype:field"`` (``"Scalars:scalars"``, ``"Transform3D:translation"``).
    timeline : str or None
        The time column; None reads the static rows.

    Returns
    -------
    times_s : ndarray or None
        Row times [s] (None for static rows).
    rows : list
        One Python value (a list of instances) per row.
    """
    times: list[np.ndarray] = []
    rows: list = []
    for chunk in recording.chunks.get(entity, []):
        if (timeline is None) != chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if name not in batch.schema.names:
            continue
        values = batch.column(name).to_pylist()
        if timeline is not None:
            if timeline not in batch.schema.names:
                continue
            ns = np.asarray(batch.column(timeline).cast("int64").to_numpy(zero_copy_only=False))
            times.append(ns.astype(np.float64) * 1e-9)
        rows += values
    if timeline is None:
        return None, rows
    t = np.concatenate(times) if times else np.zeros(0)
    order = np.argsort(t, kind="stable")
    return t[order], [rows[i] for i in order]


def times(recording: Recording, entity: str, name: str, timeline: str = "sim_time") -> np.ndarray:
    """The times [s] of the rows of one component (see :func:`component`)."""
    t, _ = component(recording, entity, name, timeline=timeline)
    return t if t is not None else np.zeros(0)


def scalars(
    recording: Recording, entity: str, timeline: str = "sim_time"
) -> tuple[np.ndarray, np.ndarray]:
    """One scalar time series: ``(times [s], values)``, one value per row, in time order."""
    t, rows = component(recording, entity, "Scalars:scalars", timeline=timeline)
    values = np.array([row[0] if row else np.nan for row in rows], dtype=np.float64)
    return (t if t is not None else np.zeros(0)), values
