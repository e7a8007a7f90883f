"""A ride's series in a recording: the steer angle, the lean reference and the path on the
ground (the steer kind's runs with a ``[ride]`` table, whose results carry ``steer_rad`` and
``lean_ref_rad``).

Entities (all on the ``sim_time`` timeline, one per run ``<label>``):

==========================================  ==============================================
``/plots/steer_deg/<label>``                steer angle delta [deg] (> 0 left)
``/plots/tilt_deg/<label>/reference``       the lean reference theta_ref [deg] (in the tilt
                                            view, lighter)
``/plots/path_m/<label>/x``, ``.../y``      the frame's position on the ground [m]
``/world/<label>/path``                     the same as a line on the floor (static, the
                                            whole run), in the run's 3D place
==========================================  ==============================================
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from ..task.result import RunResult
from .naming import Entities, lighter, packed
from .series import time_column

__all__ = ["LEAN_REF", "PATH", "STEER", "log_ride"]

STEER = f"{Entities.PLOTS}/steer_deg"
PATH = f"{Entities.PLOTS}/path_m"
LEAN_REF = "reference"  # below the run's tilt series


def _line(
    rec: rr.RecordingStream, path: str, index: rr.TimeColumn, values: np.ndarray, style: tuple
) -> str:
    color, legend, width = style
    rec.log(path, rr.SeriesLines(colors=packed(color), names=[legend], widths=[width]), static=True)
    rec.send_columns(path, indexes=[index], columns=rr.Scalars.columns(scalars=values))
    return path


def log_ride(
    rec: rr.RecordingStream,
    result: RunResult,
    label: str,
    color: tuple[int, int, int],
    display_name: str,
) -> list[str]:
    """Log a ride's steer angle, lean reference and ground path (module docstring); nothing
    for a run without a ride. Returns the entity paths written."""
    if result.steer_rad is None or result.lean_ref_rad is None or not len(result.time_s):
        return []
    index = time_column(result.time_s)
    deg = 180.0 / math.pi
    written = [
        _line(rec, f"{STEER}/{label}", index, result.steer_rad * deg, (color, display_name, 2.0)),
        _line(
            rec,
            f"{Entities.TILT}/{label}/{LEAN_REF}",
            index,
            result.lean_ref_rad * deg,
            (lighter(color), f"{display_name} lean reference", 1.0),
        ),
    ]
    frame = result.body_names.index("frame") if "frame" in result.body_names else None
    if frame is None or result.body_pos_m.shape[1] == 0:
        return written
    xy = np.asarray(result.body_pos_m[:, frame, :2], dtype=np.float64)
    for axis, values in zip("xy", xy.T, strict=True):
        style = (color if axis == "x" else lighter(color), f"{display_name} {axis}", 1.5)
        written.append(_line(rec, f"{PATH}/{label}/{axis}", index, values, style))
    finite = np.isfinite(xy).all(axis=1)
    ground = np.column_stack([xy[finite], np.full(int(finite.sum()), 0.002)])
    path = f"{Entities.world(label)}/path"
    rec.log(path, rr.LineStrips3D([ground], colors=packed(color), radii=[0.01]), static=True)
    written.append(path)
    return written
