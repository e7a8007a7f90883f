"""The log format of a run (``docs/identify.md``, ``logs/README.md``): CSV or Parquet.

One row per loop sample. Columns, the unit in brackets in the header::

    time [s], voltage [V], gyro_x [rad/s], accel_y [m/s^2], accel_z [m/s^2], encoder [count]
    and optionally current [A]

``voltage`` is the applied motor terminal voltage held from this sample to the next; ``gyro_x``
the raw gyro rate about the roll (tilt) axis as the IMU reports it (MuJoCo's site x axis: it reads
``-theta_dot``); ``accel_y``, ``accel_z`` the raw specific force along the IMU's lateral and up
axes; ``encoder`` the flywheel encoder's count (relative to the frame); ``current`` the motor
current. The CSV starts with ``#`` comment lines, two of which are required metadata::

    # encoder_ppr = 100
    # imu_height_m = 0.05

(counts per flywheel revolution, the IMU's height above the contact line [m]). A Parquet file
holds the same columns (named with their units) and the metadata as key/value schema metadata.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileio import write_atomic

__all__ = ["COLUMNS", "OPTIONAL", "Log", "read_log", "write_log"]

COLUMNS: tuple[tuple[str, str], ...] = (
    ("time", "s"),
    ("voltage", "V"),
    ("gyro_x", "rad/s"),
    ("accel_y", "m/s^2"),
    ("accel_z", "m/s^2"),
    ("encoder", "count"),
)
"""The required columns and their units, in order."""

OPTIONAL: tuple[tuple[str, str], ...] = (("current", "A"),)
"""The optional columns and their units."""

_META = ("encoder_ppr", "imu_height_m")


@dataclass(frozen=True)
class Log:
    """A run's log (module docstring), arrays of one row per sample.

    Attributes
    ----------
    time_s, voltage_v, gyro_x_rad_s, accel_y_m_s2, accel_z_m_s2 : ndarray
        The columns [s, V, rad/s, m/s^2, m/s^2].
    encoder : ndarray of int64
        The encoder counts.
    current_a : ndarray or None
        The motor current [A], None when not logged.
    encoder_ppr : int
        Counts per flywheel revolution.
    imu_height_m : float
        The IMU's height above the contact line [m].
    path : str
        Where it was read from (for errors).
    first_row : int
        The row errors name for the first sample (a CSV's line number, a Parquet file's row).
    """

    time_s: np.ndarray
    voltage_v: np.ndarray
    gyro_x_rad_s: np.ndarray
    accel_y_m_s2: np.ndarray
    accel_z_m_s2: np.ndarray
    encoder: np.ndarray
    current_a: np.ndarray | None
    encoder_ppr: int
    imu_height_m: float
    path: str = ""
    first_row: int = 1

    @property
    def period_s(self) -> float:
        """The mean sample period [s]."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    @property
    def wheel_angle_rad(self) -> np.ndarray:
        """The encoder's flywheel angle [rad]."""
        return self.encoder * (2 * math.pi / self.encoder_ppr)

    def columns(self) -> dict[str, np.ndarray]:
        """The columns by name (``current`` only when logged)."""
        out = {
            "time": self.time_s,
            "voltage": self.voltage_v,
            "gyro_x": self.gyro_x_rad_s,
            "accel_y": self.accel_y_m_s2,
            "accel_z": self.accel_z_m_s2,
            "encoder": self.encoder,
        }
        if self.current_a is not None:
            out["current"] = self.current_a
        return out


def _header(name: str, unit: str) -> str:
    return f"{name} [{unit}]"


def write_log(log: Log, path: str | Path) -> Path:
    """Write ``log`` as CSV, or Parquet when ``path`` ends in ``.parquet`` (atomically)."""
    path = Path(path)
    cols = log.columns()
    units = dict(COLUMNS + OPTIONAL)
    names = [_header(k, units[k]) for k in cols]
    meta = {"encoder_ppr": str(int(log.encoder_ppr)), "imu_height_m": repr(float(log.imu_height_m))}
    if path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table({n: cols[k] for n, k in zip(names, cols, strict=True)})
        table = table.replace_schema_metadata(meta)
        buf = io.BytesIO()
        pq.write_table(table, buf)
        return write_atomic(path, buf.getvalue())
    out = io.StringIO()
    out.write("# sbtwb run log (docs/identify.md)\n")
    for k, v in meta.items():
        out.write(f"# {k} = {v}\n")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names)
    data = [cols[k] for k in cols]
    for row in zip(*data, strict=True):
        writer.writerow([repr(float(v)) if not isinstance(v, np.integer) else int(v) for v in row])
    return write_atomic(path, out.getvalue())


def _bad(path: str, column: str | None, row: int | None, value: object, message: str) -> InputError:
    """One line naming the file, the column and the row (a CSV's line number, 1-based)."""
    key = column if row is None else f"{column or 'row'} (row {row})"
    return InputError(message, file=path, key=key, value=value, has_value=value is not None)


def _meta(path: str, meta: dict[str, str], row: dict[str, int]) -> tuple[int, float]:
    """``encoder_ppr`` and ``imu_height_m`` of the header's metadata."""
    for key in _META:
        if key not in meta:
            raise _bad(path, key, None, None, f"missing metadata (a header line '# {key} = ...')")
    try:
        ppr = int(meta["encoder_ppr"])
        height = float(meta["imu_height_m"])
    except ValueError as exc:
        key = "encoder_ppr" if "int" in str(exc) else "imu_height_m"
        raise _bad(path, key, row.get(key), meta[key], "must be a number") from None
    if ppr <= 0:
        raise _bad(path, "encoder_ppr", row.get("encoder_ppr"), ppr, "must be positive")
    if not math.isfinite(height) or height < 0.0:
        raise _bad(path, "imu_height_m", row.get("imu_height_m"), height, "must be >= 0")
    return ppr, height


def _columns(path: str, names: list[str], row: int) -> dict[str, int]:
    """Column index by name, the units checked (``name [unit]``)."""
    units = dict(COLUMNS + OPTIONAL)
    found: dict[str, int] = {}
    for j, text in enumerate(names):
        name, _, rest = text.strip().partition("[")
        name = name.strip()
        if name not in units:
            raise _bad(path, text.strip(), row, None, f"unknown column (known: {', '.join(units)})")
        unit = rest.rstrip().removesuffix("]").strip()
        if not rest or unit != units[name]:
            want = f"the header must read '{name} [{units[name]}]'"
            raise _bad(path, name, row, text.strip(), want)
        found[name] = j
    for name, _ in COLUMNS:
        if name not in found:
            has = ", ".join(found)
            raise _bad(path, name, row, None, f"missing column (the header has: {has})")
    return found


def _csv_table(path: str, text: str) -> tuple[dict[str, str], dict[str, int], dict, int]:
    """The metadata, their lines, the values by column, and the first data line."""
    lines = text.splitlines()
    meta: dict[str, str] = {}
    meta_row: dict[str, int] = {}
    i = 0
    while i < len(lines) and (lines[i].startswith("#") or not lines[i].strip()):
        body = lines[i].lstrip("#").strip()
        if "=" in body:
            k, _, v = body.partition("=")
            meta[k.strip()] = v.strip()
            meta_row[k.strip()] = i + 1
        i += 1
    if i >= len(lines):
        raise _bad(path, None, i + 1, None, "empty log (no header row)")
    names = next(csv.reader([lines[i]]))
    index = _columns(path, names, i + 1)
    header_line = i + 1
    rows = list(csv.reader(lines[i + 1 :]))
    values: dict[str, np.ndarray] = {}
    for name, j in index.items():
        column = np.empty(len(rows))
        for r, cells in enumerate(rows):
            line = header_line + 1 + r
            if j >= len(cells):
                raise _bad(path, name, line, None, "missing value")
            try:
                column[r] = float(cells[j])
            except ValueError:
                raise _bad(path, name, line, cells[j], "not a number") from None
        values[name] = column
    return meta, meta_row, values, header_line + 1


def _parquet_table(path: str) -> tuple[dict[str, str], dict[str, int], dict, int]:
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow's own errors: not a Parquet file
        raise _bad(path, None, None, None, f"not a Parquet log ({type(exc).__name__})") from None
    raw = table.schema.metadata or {}
    meta = {k.decode(): v.decode() for k, v in raw.items() if k.decode() in _META}
    index = _columns(path, list(table.column_names), 0)
    values = {n: table.column(j).to_numpy().astype(float) for n, j in index.items()}
    return meta, {}, values, 1


def _check_values(path: str, values: dict[str, np.ndarray], first: int) -> None:
    """Finite values, increasing time, at least two rows."""
    n = values["time"].size
    if n < 2:
        raise _bad(path, "time", first + n, None, f"the log has {n} data row(s), needs 2 or more")
    for name, column in values.items():
        bad = np.flatnonzero(~np.isfinite(column))
        if bad.size:
            raise _bad(path, name, first + int(bad[0]), float(column[bad[0]]), "not finite")
    t = values["time"]
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        r = int(bad[0]) + 1
        what = "duplicated time" if step[bad[0]] == 0.0 else "time goes backwards"
        raise _bad(path, "time", first + r, float(t[r]), f"{what} (previous row {t[r - 1]!r})")
    enc = values["encoder"]
    bad = np.flatnonzero(enc != np.rint(enc))
    if bad.size:
        raise _bad(path, "encoder", first + int(bad[0]), float(enc[bad[0]]), "not a whole count")


def read_log(path: str | Path) -> Log:
    """Read a log (module docstring): CSV, or Parquet for a ``.parquet`` file.

    Raises
    ------
    InputError
        A missing file or column, a wrong unit header, a non-number, NaN or infinity, time that
        does not increase (or repeats), missing metadata, fewer than two rows: one line naming
        the file, the column and the row (the CSV's line number, a Parquet file's row).
    """
    path = Path(path)
    name = str(path)
    if not path.is_file():
        raise InputError("no such log file", key="log", value=name)
    if path.suffix == ".parquet":
        meta, meta_row, values, first = _parquet_table(name)
    else:
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise _bad(name, None, None, None, "not a text (CSV) log") from None
        meta, meta_row, values, first = _csv_table(name, text)
    ppr, height = _meta(name, meta, meta_row)
    _check_values(name, values, first)
    return Log(
        time_s=values["time"],
        voltage_v=values["voltage"],
        gyro_x_rad_s=values["gyro_x"],
        accel_y_m_s2=values["accel_y"],
        accel_z_m_s2=values["accel_z"],
        encoder=values["encoder"].astype(np.int64),
        current_a=values.get("current"),
        encoder_ppr=ppr,
        imu_height_m=height,
        path=name,
        first_row=first,
    )
