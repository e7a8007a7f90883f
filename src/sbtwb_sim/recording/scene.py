"""A run's bicycle in motion: body poses per logged step, push and wind arrows, the payload.

Each run's bicycle sits at ``/world/<label>``, shifted sideways (static transform) so that the
bicycles of several controllers stand side by side. Every stored body is an entity
``/world/<label>/<body>`` whose ``Transform3D`` (MuJoCo's world pose of the body) is logged at
every sample in one ``send_columns`` call. Arrows and the payload sit below the frame body, in its
coordinates, so they lean with it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import rerun as rr

from ..sim.config import SimConfig
from ..task.result import Event, RunResult
from .geometry import GeomShape, wxyz_to_xyzw
from .naming import Entities, lighter, packed
from .series import time_column

__all__ = [
    "FrameInfo",
    "Layout",
    "layout_for",
    "log_disturbance_arrows",
    "log_name_tag",
    "log_payload",
    "log_poses",
]

#: Length of the arrow of the largest disturbance force of a run [m].
ARROW_LENGTH_M = 0.4
_WATER_DENSITY = 1000.0


@dataclass(frozen=True)
class Layout:
    """Where the bicycles stand.

    Attributes
    ----------
    axis : ndarray, shape (3,)
        World direction along which successive bicycles are placed (across the bicycles).
    spacing_m : float
        Distance between neighbours [m].
    height_m : float
        Height of one bicycle [m] (for the camera).
    length_axis : ndarray, shape (3,)
        World direction of a bicycle's length.
    """

    axis: np.ndarray
    spacing_m: float
    height_m: float
    length_axis: np.ndarray

    def offset(self, index: int, runs: int = 1) -> np.ndarray:
        """World translation of the ``index``-th of ``runs`` bicycles, the row centred [m]."""
        return self.axis * (self.spacing_m * (index - (max(runs, 1) - 1) / 2.0))


@dataclass(frozen=True)
class FrameInfo:
    """The frame body and its tilt axis, in the frame's coordinates (see ``tilt_anchor``)."""

    body: str
    anchor_m: np.ndarray
    up: np.ndarray
    lateral: np.ndarray


def _world_points(shapes: Sequence[GeomShape], body_pos: np.ndarray, body_quat: np.ndarray):
    points = []
    for shape in shapes:
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(body_quat, dtype=np.float64))
        center = rot.reshape(3, 3) @ shape.pos_m + body_pos
        reach = float(np.max(shape.size_m)) if shape.kind != "mesh" else 0.0
        points.append(center - reach)
        points.append(center + reach)
    return points


def layout_for(
    geometry: dict[str, list[GeomShape]],
    body_names: Sequence[str],
    body_pos: np.ndarray,
    body_quat: np.ndarray,
) -> Layout:
    """Side-by-side layout from the bicycle's extent at its first pose.

    The bicycles are placed along the horizontal axis across the longer horizontal extent (the
    bicycle's length), ``max(1 m, 2.5 x height)`` apart, so that neighbours do not touch even
    when one falls.
    """
    points = []
    for i, name in enumerate(body_names):
        points += _world_points(geometry.get(name, []), body_pos[i], body_quat[i])
    if points:
        pts = np.array(points)
        extent = pts.max(axis=0) - pts.min(axis=0)
        height = float(pts[:, 2].max() - min(0.0, pts[:, 2].min()))
    else:
        extent, height = np.array([1.0, 0.4, 0.5]), 0.5
    along_x = extent[0] >= extent[1]
    axis = np.array([0.0, 1.0, 0.0]) if along_x else np.array([1.0, 0.0, 0.0])
    length_axis = np.array([1.0, 0.0, 0.0]) if along_x else np.array([0.0, 1.0, 0.0])
    return Layout(axis, max(1.0, 2.5 * height), max(height, 0.1), length_axis)


def log_poses(
    rec: rr.RecordingStream,
    result: RunResult,
    label: str,
    offset: np.ndarray,
    bodies: Sequence[str] | None = None,
) -> list[str]:
    """Log the bicycle's static offset and the bodies' poses at every sample (every sample with
    a finite pose: a diverged run may end in NaN).

    Parameters
    ----------
    bodies : sequence of str, optional
        The bodies to pose (default: all of ``result.body_names``); a body with nothing drawn on
        it need not be.

    Returns
    -------
    list of str
        The body entities written.
    """
    rec.log(Entities.world(label), rr.Transform3D(translation=offset), static=True)
    index = time_column(result.time_s)
    pos = np.asarray(result.body_pos_m, dtype=np.float64)
    quat = np.asarray(result.body_quat_wxyz, dtype=np.float64)
    wanted = set(result.body_names if bodies is None else bodies)
    written = []
    for i, name in enumerate(result.body_names):
        if name not in wanted:
            continue
        path = Entities.body(label, name)
        finite = np.isfinite(pos[:, i, :]).all(axis=1) & np.isfinite(quat[:, i, :]).all(axis=1)
        if finite.all():
            body_index, p, q = index, pos[:, i, :], quat[:, i, :]
        else:  # a diverged run's last samples: no pose rather than a NaN one
            body_index = time_column(np.asarray(result.time_s)[finite])
            p, q = pos[finite, i, :], quat[finite, i, :]
        rec.send_columns(
            path,
            indexes=[body_index],
            columns=rr.Transform3D.columns(translation=p, quaternion=wxyz_to_xyzw(q)),
        )
        written.append(path)
    return written


def log_name_tag(
    rec: rr.RecordingStream, label: str, name: str, color: tuple[int, int, int], height_m: float
) -> str:
    """A dot in the run's colour above its bicycle, labelled with its name (static)."""
    path = f"{Entities.world(label)}/name"
    rec.log(
        path,
        rr.Points3D(
            positions=[[0.0, 0.0, height_m + 0.12]],
            labels=[name],
            colors=packed(color),
            radii=[0.025],
            show_labels=True,
        ),
        static=True,
    )
    return path


def _height_at(time_s: float, events: Sequence[Event], config: SimConfig | None) -> float | None:
    """Height [m] of the push or wind acting at ``time_s``: from the event data, else the config."""
    for event in reversed(events):
        if event.kind in ("push", "wind_on") and event.time_s <= time_s + 1e-9:
            height = event.data.get("height_m")
            if height is not None:
                return float(height)
            break
    if config is not None:
        for push in config.pushes:
            if push.time_s - 1e-9 <= time_s <= push.time_s + push.duration_s + 1e-9:
                return push.height_m
        for wind in config.winds:
            if wind.start_s - 1e-9 <= time_s <= wind.stop_s + 1e-9:
                return wind.height_m
    return None


def log_disturbance_arrows(
    rec: rr.RecordingStream,
    result: RunResult,
    label: str,
    frame: FrameInfo,
    color: tuple[int, int, int],
    *,
    config: SimConfig | None = None,
    default_height_m: float = 0.3,
) -> str | None:
    """Arrows of the lateral disturbance force while it acts (pushes, wind).

    The arrow is logged at each sample where ``disturbance_force_n`` changes, and cleared when it
    returns to zero; it points where the force pushes (towards +theta for a positive force) at
    the height where it acts, its length proportional to the force (the run's largest is
    :data:`ARROW_LENGTH_M`).

    Returns
    -------
    str or None
        The entity written, None if the run has no disturbance force.
    """
    force = np.asarray(result.disturbance_force_n, dtype=np.float64)
    time_s = np.asarray(result.time_s, dtype=np.float64)
    finite = np.where(np.isfinite(force), force, 0.0)
    if not finite.size or not np.any(finite != 0.0):
        return None
    change = np.flatnonzero(np.diff(finite, prepend=0.0) != 0.0)
    values = finite[change]
    times = time_s[change]
    scale = ARROW_LENGTH_M / float(np.max(np.abs(finite)))
    vectors, origins, labels, lengths = [], [], [], []
    for t, value in zip(times, values, strict=True):
        if value == 0.0:
            lengths.append(0)
            continue
        height = _height_at(float(t), result.events, config)
        height = default_height_m if height is None else height
        origin = frame.anchor_m + frame.up * height
        vector = frame.lateral * (value * scale)
        # The arrow ends at the point where the force acts.
        origins.append(origin - vector)
        vectors.append(vector)
        labels.append(f"{value:.3g} N")
        lengths.append(1)
    path = f"{Entities.body(label, frame.body)}/disturbance"
    rec.log(path, rr.Arrows3D.from_fields(colors=packed(color), radii=[0.012]), static=True)
    columns = rr.Arrows3D.columns(
        vectors=np.array(vectors).reshape(-1, 3),
        origins=np.array(origins).reshape(-1, 3),
        labels=labels,
    ).partition(lengths)
    rec.send_columns(path, indexes=[time_column(times)], columns=columns)
    return path


def log_payload(
    rec: rr.RecordingStream,
    result: RunResult,
    label: str,
    frame: FrameInfo,
    color: tuple[int, int, int],
    *,
    config: SimConfig | None = None,
) -> str | None:
    """A sphere for the payload while it is on (a water-density ball of its mass).

    Returns
    -------
    str or None
        The entity written, None if the run has no load change.
    """
    loads = [e for e in result.events if e.kind in ("load_on", "load_off")]
    if not loads and config is not None and config.loads:
        for load in config.loads:
            data = {"mass_kg": load.mass_kg, "height_m": load.height_m, "offset_m": load.offset_m}
            loads.append(Event(load.add_s, "load_on", "", data))
            if load.remove_s is not None:
                loads.append(Event(load.remove_s, "load_off", "", data))
        loads.sort(key=lambda e: e.time_s)
    if not loads:
        return None
    times, centers, half_sizes, lengths = [], [], [], []
    for event in loads:
        times.append(event.time_s)
        if event.kind == "load_off":
            lengths.append(0)
            continue
        mass = float(event.data.get("mass_kg", 1.0))
        height = float(event.data.get("height_m", 0.3))
        offset = float(event.data.get("offset_m", 0.0))
        radius = (3.0 * mass / (4.0 * np.pi * _WATER_DENSITY)) ** (1.0 / 3.0)
        centers.append(frame.anchor_m + frame.up * height + frame.lateral * offset)
        half_sizes.append([radius] * 3)
        lengths.append(1)
    path = f"{Entities.body(label, frame.body)}/payload"
    rec.log(
        path,
        rr.Ellipsoids3D.from_fields(colors=packed(lighter(color, 0.3)), fill_mode="solid"),
        static=True,
    )
    columns = rr.Ellipsoids3D.columns(
        centers=np.array(centers).reshape(-1, 3), half_sizes=np.array(half_sizes).reshape(-1, 3)
    ).partition(lengths)
    rec.send_columns(path, indexes=[time_column(np.array(times))], columns=columns)
    return path
