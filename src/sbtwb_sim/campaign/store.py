"""A campaign's output folder: the manifest, the samples, one Parquet file per finished batch.

Layout of ``DIR``::

    campaign.json       what is being computed (file, sample count, seed, fingerprint)
    samples.parquet     the drawn sample values, one row per sample
    batches/C-SSSSSSS.parquet
                        one file per finished batch (controller index C, first sample S),
                        written to a temporary name and renamed: a file there is complete
    runs.parquet        every batch, assembled in (controller, sample) order at the end

Every file is written atomically by :func:`sbtwb_sim.fileio.write_atomic` (a temporary file in
the same folder, then a rename), mode 0666 less the umask. ``--resume`` reads ``batches/`` to
know what is done; the fingerprint in ``campaign.json`` makes sure it continues the same
campaign.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from ..errors import InputError
from ..fileio import write_atomic

__all__ = ["Store", "table_from_columns", "table_from_rows"]

_FORMAT = 1
_STRING = {"controller", "outcome"}
_INT = {"sample", "physics_steps"}


def _arrow_type(name: str, values: Sequence[Any]) -> Any:
    if name in _STRING:
        return pa.string()
    if name in _INT:
        return pa.int64()
    kinds = {type(v) for v in values if v is not None}
    if kinds and kinds <= {bool}:
        return pa.bool_()
    if kinds and kinds <= {int}:
        return pa.int64()
    if kinds and kinds <= {str}:
        return pa.string()
    if kinds <= {int, float}:
        return pa.float64()
    return None  # mixed (e.g. "unlimited" and numbers): stored as text


def table_from_columns(columns: dict[str, Sequence[Any]]) -> Any:
    """A pyarrow Table from named columns, with the types this module fixes for them."""
    arrays = {}
    for name, values in columns.items():
        kind = _arrow_type(name, values)
        if kind is None:
            arrays[name] = pa.array([None if v is None else str(v) for v in values], pa.string())
        else:
            arrays[name] = pa.array(list(values), kind)
    return pa.table(arrays)


def table_from_rows(rows: Sequence[dict[str, Any]]) -> Any:
    """A pyarrow Table from records that share their keys (order of the first record)."""
    names = list(rows[0]) if rows else []
    return table_from_columns({k: [r.get(k) for r in rows] for k in names})


def _parquet_bytes(table: Any) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def fingerprint(parts: Iterable[bytes | str]) -> str:
    """SHA-256 of the parts (each length-prefixed), hex."""
    h = hashlib.sha256()
    for part in parts:
        data = part.encode("utf-8") if isinstance(part, str) else part
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


class Store:
    """The output folder of one campaign.

    Parameters
    ----------
    root : Path
        ``DIR`` of ``--out DIR`` (created if needed).
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.batches = self.root / "batches"
        self.manifest_path = self.root / "campaign.json"
        self.samples_path = self.root / "samples.parquet"
        self.runs_path = self.root / "runs.parquet"

    def check_resumable(self) -> None:
        """Check, before anything is drawn or written, that the folder holds a campaign.

        Raises
        ------
        InputError
            The folder does not exist, or holds no ``campaign.json`` (nothing is created).
        """
        if not self.manifest_path.is_file():
            what = "does not exist" if not self.root.exists() else "holds no campaign.json"
            raise InputError(
                f"{what}: nothing to `resume` (leave it out to start a new campaign)",
                key="out",
                value=str(self.root),
            )

    def prepare(
        self, manifest: dict[str, Any], samples: dict[str, list[Any]], *, resume: bool
    ) -> dict[str, Any] | None:
        """Create the folder, or check that a resumed campaign (``resume``) is the same one.

        Returns the manifest of the campaign being resumed, None for a new one.

        Raises
        ------
        InputError
            The folder cannot be written; it holds another campaign (or one, without
            ``resume``); ``resume`` with nothing to resume.
        """
        try:
            self.batches.mkdir(parents=True, exist_ok=True)
            probe = tempfile.NamedTemporaryFile(dir=self.root, prefix=".probe", delete=True)
            probe.close()
        except OSError as exc:
            raise InputError(
                f"cannot write there ({exc.strerror})", key="out", value=str(self.root)
            ) from None
        existing = self.read_manifest()
        if existing is None:
            if resume and any(self.batches.glob("*.parquet")):
                raise InputError(
                    "has batches but no campaign.json: not a campaign folder",
                    key="out",
                    value=str(self.root),
                )
            manifest = {"format": _FORMAT, **manifest}
            write_atomic(self.samples_path, _parquet_bytes(table_from_columns(samples)))
            write_atomic(self.manifest_path, json.dumps(manifest, indent=2).encode())
            return None
        if not resume:
            raise InputError(
                "already holds a campaign: pass `resume` to continue it, or choose another `out`",
                key="out",
                value=str(self.root),
            )
        if existing.get("fingerprint") != manifest["fingerprint"]:
            what = ", ".join(
                f"{k} {existing.get(k)!r} -> {manifest[k]!r}"
                for k in ("file", "samples", "controllers")
                if existing.get(k) != manifest.get(k)
            )
            raise InputError(
                "holds a different campaign ("
                + (what or "its file or controllers changed")
                + "): `resume` needs the same file, `samples` and controllers",
                key="resume",
                value=str(self.root),
            )
        for stale in self.batches.glob(".*.tmp"):  # a batch being written when it stopped
            stale.unlink(missing_ok=True)
        return existing

    def add_invocation(self, record: dict[str, Any]) -> list[dict[str, Any]]:
        """Append what one invocation computed (runs, executor, wall time) to the manifest;
        returns every invocation so far."""
        manifest = self.read_manifest() or {}
        manifest.setdefault("invocations", []).append(record)
        write_atomic(self.manifest_path, json.dumps(manifest, indent=2).encode())
        return manifest["invocations"]

    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest, or None if the folder has none."""
        if not self.manifest_path.is_file():
            return None
        try:
            return json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"unreadable ({exc})", file=str(self.manifest_path)) from None

    def batch_files(self) -> list[Path]:
        """The finished batch files (temporary files excluded)."""
        return sorted(p for p in self.batches.glob("*.parquet") if not p.name.startswith("."))

    def finished(self) -> set[tuple[str, int]]:
        """The (controller, sample) pairs already computed."""
        done: set[tuple[str, int]] = set()
        for path in self.batch_files():
            table = pq.read_table(path, columns=["controller", "sample"])
            done.update(
                zip(table["controller"].to_pylist(), table["sample"].to_pylist(), strict=True)
            )
        return done

    def write_batch(self, controller_index: int, rows: Sequence[dict[str, Any]]) -> Path:
        """Save one finished batch atomically; returns its file."""
        first = min(r["sample"] for r in rows)
        path = self.batches / f"{controller_index:02d}-{first:07d}.parquet"
        return write_atomic(path, _parquet_bytes(table_from_rows(rows)))

    def assemble(self, controllers: Sequence[str], samples: dict[str, list[Any]]) -> Any:
        """Join every batch with the sample values into ``runs.parquet``; returns the table.

        Rows are ordered by controller (campaign order), then sample. Raises RuntimeError if a
        (controller, sample) pair is missing or duplicated.
        """
        n = len(next(iter(samples.values()))) if samples else self._count()
        tables = [pq.read_table(p) for p in self.batch_files()]
        runs = pa.concat_tables(tables, promote_options="permissive")
        order = pc.index_in(runs["controller"], value_set=pa.array(list(controllers)))
        key = pc.add(pc.multiply(pc.cast(order, pa.int64()), n + 1), runs["sample"])
        if len(runs) != n * len(controllers) or len(pc.unique(key)) != len(runs):
            raise RuntimeError(f"{len(runs)} rows for {n} samples x {len(controllers)} controllers")
        runs = runs.take(pc.sort_indices(key))
        sample_cols = table_from_columns(samples)
        index = runs["sample"]
        columns = {"sample": index, "controller": runs["controller"]}
        for name in sample_cols.column_names:
            columns[name] = pc.take(sample_cols[name], index)
        for name in runs.column_names:
            if name not in columns:
                columns[name] = runs[name]
        table = pa.table(columns)
        write_atomic(self.runs_path, _parquet_bytes(table))
        return table

    def _count(self) -> int:
        manifest = self.read_manifest() or {}
        return int(manifest.get("samples", 0))

    def write_text(self, name: str, text: str) -> Path:
        """Write a text file of the folder atomically."""
        return write_atomic(self.root / name, text.encode("utf-8"))
