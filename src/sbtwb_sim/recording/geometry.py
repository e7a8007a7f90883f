"""The bicycle in 3D, from the MjModel's own geoms.

Each visible geom (group 0-2, alpha > 0) is assigned to the body that carries it, or, when that
body's pose is not stored in the run, to its nearest ancestor that is (the relative pose taken at
the model's reference configuration ``qpos0``). Geoms of the world body (the ground) stay in the
world. The shapes are logged once, static, below the body's entity, batched by kind:
boxes (``rr.Boxes3D``), cylinders (``rr.Cylinders3D``), capsules (``rr.Capsules3D``), spheres and
ellipsoids (``rr.Ellipsoids3D``), meshes (``rr.Mesh3D``) and planes (thin boxes).

The flywheel gets a radial mark (a bright bar across its largest cylinder) unless the model already
has a geom named ``*mark*`` on it, so that its rotation shows.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np
import rerun as rr

from .naming import safe_part

__all__ = [
    "HIDDEN_BODIES",
    "GeomShape",
    "body_archetypes",
    "body_geometry",
    "flywheel_body",
    "flywheel_mark",
    "frame_body",
    "log_archetypes",
    "log_body_geometry",
    "log_world_geometry",
    "reference_poses",
    "shape_archetypes",
    "tilt_anchor",
    "wxyz_to_xyzw",
]

_KINDS = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0])
_MARK_COLOR = (255, 214, 10)
_PLANE_HALF_THICKNESS_M = 0.002
_PLANE_MARGIN_M = 1.0

#: Bodies drawn by the recording itself rather than from their geoms.
HIDDEN_BODIES: tuple[str, ...] = ("payload",)


@dataclass(frozen=True)
class GeomShape:
    """One geom, posed in the frame of the body it moves with.

    Attributes
    ----------
    name : str
        The geom's name (``geom<id>`` if it has none).
    kind : str
        ``"box"``, ``"cylinder"``, ``"capsule"``, ``"sphere"``, ``"ellipsoid"``, ``"mesh"`` or
        ``"plane"``.
    pos_m : ndarray, shape (3,)
        Centre in the owner body's frame [m].
    quat_wxyz : ndarray, shape (4,)
        Orientation in the owner body's frame.
    size_m : ndarray, shape (3,)
        MuJoCo's ``geom_size`` [m] (half sizes, radius and half length, ...).
    rgba : ndarray, shape (4,)
        Colour, 0-1.
    vertices_m : ndarray or None, shape (V, 3)
        Mesh vertices in the geom's frame [m] (meshes only).
    faces : ndarray or None, shape (F, 3)
        Mesh triangles (meshes only).
    """

    name: str
    kind: str
    pos_m: np.ndarray
    quat_wxyz: np.ndarray
    size_m: np.ndarray
    rgba: np.ndarray
    vertices_m: np.ndarray | None = None
    faces: np.ndarray | None = None


def wxyz_to_xyzw(quat: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternions (last axis) as Rerun's (x, y, z, w)."""
    quat = np.asarray(quat, dtype=np.float64)
    return np.concatenate([quat[..., 1:4], quat[..., 0:1]], axis=-1)


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, index: int) -> str:
    return mujoco.mj_id2name(model, obj, index) or ""


def reference_poses(model: mujoco.MjModel) -> mujoco.MjData:
    """MjData at ``qpos0`` after forward kinematics (world poses of bodies, geoms, joints)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data


def _mat_to_quat(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(mat, dtype=np.float64).reshape(9))
    return quat


def _rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    rgba = np.array(model.geom_rgba[geom], dtype=np.float64)
    mat = int(model.geom_matid[geom])
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = np.array(model.mat_rgba[mat], dtype=np.float64)
    return rgba


def _descends(model: mujoco.MjModel, body: int, ancestors: set[int]) -> bool:
    while body > 0:
        if body in ancestors:
            return True
        body = int(model.body_parentid[body])
    return False


def _owner(model: mujoco.MjModel, body: int, stored: set[int]) -> int:
    while body != 0 and body not in stored:
        body = int(model.body_parentid[body])
    return body


def body_geometry(
    model: mujoco.MjModel,
    bodies: Sequence[str],
    *,
    max_group: int = 2,
    hidden: Sequence[str] = HIDDEN_BODIES,
) -> dict[str, list[GeomShape]]:
    """The visible geoms, grouped by the stored body they move with.

    Parameters
    ----------
    model : mujoco.MjModel
        The model.
    bodies : sequence of str
        The bodies whose poses the run stores (``RunResult.body_names``).
    max_group : int
        Geoms in a higher ``group`` (collision-only, by MuJoCo's convention) are left out.
    hidden : sequence of str
        Bodies whose geoms (and their descendants') are left out: the ``payload``, which the
        simulation moves into place only while a load is on (the recording draws the load itself).

    Returns
    -------
    dict
        ``{body name: [GeomShape, ...]}`` for each of ``bodies`` that has geoms, and ``""`` for
        the world body's own (the ground), posed in the world.
    """
    ids = {}
    for name in bodies:
        index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if index > 0:
            ids[index] = name
    hidden_ids = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) for name in hidden}
    hidden_ids.discard(-1)
    data = reference_poses(model)
    shapes: dict[str, list[GeomShape]] = defaultdict(list)
    for geom in range(model.ngeom):
        kind = _KINDS.get(int(model.geom_type[geom]))
        rgba = _rgba(model, geom)
        if kind is None or rgba[3] <= 0.0 or int(model.geom_group[geom]) > max_group:
            continue
        if _descends(model, int(model.geom_bodyid[geom]), hidden_ids):
            continue
        owner = _owner(model, int(model.geom_bodyid[geom]), set(ids))
        # Pose relative to the owner: inv(T_owner) * T_geom, at qpos0.
        rot_owner = data.xmat[owner].reshape(3, 3)
        rot_geom = data.geom_xmat[geom].reshape(3, 3)
        pos = rot_owner.T @ (data.geom_xpos[geom] - data.xpos[owner])
        quat = _mat_to_quat(rot_owner.T @ rot_geom)
        vertices = faces = None
        if kind == "mesh":
            mesh = int(model.geom_dataid[geom])
            v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
            f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
            vertices = np.array(model.mesh_vert[v0 : v0 + nv], dtype=np.float64)
            faces = np.array(model.mesh_face[f0 : f0 + nf], dtype=np.uint32)
        shapes[ids.get(owner, "")].append(
            GeomShape(
                name=_name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"geom{geom}",
                kind=kind,
                pos_m=pos,
                quat_wxyz=quat,
                size_m=np.array(model.geom_size[geom], dtype=np.float64),
                rgba=rgba,
                vertices_m=vertices,
                faces=faces,
            )
        )
    return dict(shapes)


def _joint_body(model: mujoco.MjModel, joint_name: str) -> int:
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint_name)
    return int(model.jnt_bodyid[joint]) if joint >= 0 else -1


def frame_body(model: mujoco.MjModel, bodies: Sequence[str]) -> str | None:
    """The frame: the body of the ``tilt`` joint, else one named ``frame``, else the first."""
    body = _joint_body(model, "tilt")
    if body > 0:
        return _name(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if "frame" in bodies:
        return "frame"
    return bodies[0] if bodies else None


def flywheel_body(model: mujoco.MjModel) -> str | None:
    """The flywheel: the body of the ``flywheel`` joint, else one named ``flywheel``."""
    body = _joint_body(model, "flywheel")
    if body > 0:
        return _name(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "flywheel") > 0:
        return "flywheel"
    return None


def tilt_anchor(model: mujoco.MjModel, frame: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The contact line and the upright direction in the frame body's coordinates.

    Returns
    -------
    anchor_m : ndarray, shape (3,)
        A point of the tilt axis (the ``tilt`` joint's anchor, else the body origin) [m].
    up : ndarray, shape (3,)
        World +z at the reference pose, in body coordinates (unit).
    lateral : ndarray, shape (3,)
        The direction a point above the axis moves for increasing theta (unit; axis x up).
    """
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, frame)
    data = reference_poses(model)
    up = data.xmat[body].reshape(3, 3).T @ np.array([0.0, 0.0, 1.0])
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "tilt")
    if joint >= 0 and int(model.jnt_bodyid[joint]) == body:
        anchor = np.array(model.jnt_pos[joint], dtype=np.float64)
        axis = np.array(model.jnt_axis[joint], dtype=np.float64)
    else:  # a free frame (the wheels model): theta turns about -x, as the hinge's axis
        anchor = np.zeros(3)
        axis = data.xmat[body].reshape(3, 3).T @ np.array([-1.0, 0.0, 0.0])
    lateral = np.cross(axis, up)
    norm = np.linalg.norm(lateral)
    lateral = lateral / norm if norm > 0 else np.array([0.0, 1.0, 0.0])
    return anchor, up, lateral


def _colors(shapes: Sequence[GeomShape]) -> np.ndarray:
    """Packed ``0xRRGGBBAA`` colours (uint32), Rerun's fast path."""
    rgba = np.clip(np.round(np.array([s.rgba for s in shapes]) * 255.0), 0, 255).astype(np.uint32)
    return (rgba[:, 0] << 24) | (rgba[:, 1] << 16) | (rgba[:, 2] << 8) | rgba[:, 3]


def _rotate(quat_wxyz: np.ndarray, vector: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vector, dtype=np.float64), quat_wxyz)
    return out


def shape_archetypes(shapes: Sequence[GeomShape]) -> list[tuple[str, Any]]:
    """Rerun archetypes for ``shapes``, batched by kind: ``[(path suffix, archetype), ...]``.

    Suffixes are ``geoms/<kind>`` (``geoms/mesh/<geom>`` for meshes). Built once, they can be
    logged for any number of bicycles.
    """
    by_kind: dict[str, list[GeomShape]] = defaultdict(list)
    for shape in shapes:
        by_kind[shape.kind].append(shape)
    out: list[tuple[str, Any]] = []
    for kind, group in by_kind.items():
        centers = np.array([s.pos_m for s in group])
        quats = wxyz_to_xyzw(np.array([s.quat_wxyz for s in group]))
        sizes = np.array([s.size_m for s in group])
        colors = _colors(group)
        labels = [s.name for s in group]
        common = {"colors": colors, "labels": labels, "show_labels": False, "fill_mode": "solid"}
        path = f"geoms/{kind}"
        if kind == "box":
            out.append(
                (path, rr.Boxes3D(half_sizes=sizes, centers=centers, quaternions=quats, **common))
            )
        elif kind == "plane":
            half = sizes.copy()
            half[:, 2] = _PLANE_HALF_THICKNESS_M
            half[:, :2] = np.where(half[:, :2] > 0, half[:, :2], 5.0)
            out.append(
                (path, rr.Boxes3D(half_sizes=half, centers=centers, quaternions=quats, **common))
            )
        elif kind == "cylinder":
            out.append(
                (
                    path,
                    rr.Cylinders3D(
                        lengths=2.0 * sizes[:, 1],
                        radii=sizes[:, 0],
                        centers=centers,
                        quaternions=quats,
                        **common,
                    ),
                )
            )
        elif kind == "capsule":
            # Rerun's capsule runs from its origin to +length along z; MuJoCo's is centred.
            starts = np.array(
                [s.pos_m - _rotate(s.quat_wxyz, [0.0, 0.0, s.size_m[1]]) for s in group]
            )
            out.append(
                (
                    path,
                    rr.Capsules3D(
                        lengths=2.0 * sizes[:, 1],
                        radii=sizes[:, 0],
                        translations=starts,
                        quaternions=quats,
                        **common,
                    ),
                )
            )
        elif kind in ("sphere", "ellipsoid"):
            half = sizes if kind == "ellipsoid" else np.repeat(sizes[:, :1], 3, axis=1)
            out.append(
                (
                    path,
                    rr.Ellipsoids3D(half_sizes=half, centers=centers, quaternions=quats, **common),
                )
            )
        elif kind == "mesh":
            for shape, color in zip(group, colors, strict=True):
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, shape.quat_wxyz)
                vertices = shape.vertices_m @ rot.reshape(3, 3).T + shape.pos_m
                mesh = rr.Mesh3D(
                    vertex_positions=vertices, triangle_indices=shape.faces, albedo_factor=color
                )
                out.append((f"geoms/mesh/{safe_part(shape.name)}", mesh))
    return out


def _log_shapes(rec: rr.RecordingStream, root: str, shapes: Sequence[GeomShape]) -> list[str]:
    return log_archetypes(rec, root, shape_archetypes(shapes))


def log_archetypes(
    rec: rr.RecordingStream, root: str, archetypes: Sequence[tuple[str, Any]]
) -> list[str]:
    """Log prebuilt ``(suffix, archetype)`` pairs static below ``root``; returns the paths."""
    written = []
    for suffix, archetype in archetypes:
        path = f"{root}/{suffix}"
        rec.log(path, archetype, static=True)
        written.append(path)
    return written


def flywheel_mark(shapes: Sequence[GeomShape]) -> GeomShape | None:
    """A bright radial bar across the flywheel's largest cylinder (None if it has none)."""
    if any("mark" in s.name.lower() for s in shapes):
        return None
    discs = [s for s in shapes if s.kind == "cylinder"]
    if not discs:
        return None
    disc = max(discs, key=lambda s: s.size_m[0])
    radius, half_length = float(disc.size_m[0]), float(disc.size_m[1])
    # In the disc frame (axis z): a bar from near the hub to the rim, proud of both faces.
    center = disc.pos_m + _rotate(disc.quat_wxyz, [0.55 * radius, 0.0, 0.0])
    return GeomShape(
        name="flywheel_mark",
        kind="box",
        pos_m=center,
        quat_wxyz=np.array(disc.quat_wxyz),
        size_m=np.array([0.42 * radius, 0.06 * radius, 1.2 * half_length + 0.002]),
        rgba=np.array([*_MARK_COLOR, 255]) / 255.0,
    )


def body_archetypes(
    geometry: dict[str, list[GeomShape]], *, flywheel: str | None = None
) -> dict[str, list[tuple[str, Any]]]:
    """The archetypes of every stored body's shapes (the world's own excluded), the flywheel's
    mark included: ``{body: [(path suffix, archetype), ...]}`` (see :func:`shape_archetypes`)."""
    out: dict[str, list[tuple[str, Any]]] = {}
    for body, shapes in geometry.items():
        if not body:
            continue
        items = shape_archetypes(shapes)
        if body == flywheel:
            mark = flywheel_mark(shapes)
            if mark is not None:
                items.append(
                    (
                        "mark",
                        rr.Boxes3D(
                            half_sizes=[mark.size_m],
                            centers=[mark.pos_m],
                            quaternions=wxyz_to_xyzw(mark.quat_wxyz[None, :]),
                            colors=_colors([mark]),
                            fill_mode="solid",
                            labels=[mark.name],
                            show_labels=False,
                        ),
                    )
                )
        out[body] = items
    return out


def log_body_geometry(
    rec: rr.RecordingStream,
    root: str,
    geometry: dict[str, list[GeomShape]],
    *,
    flywheel: str | None = None,
    entity_of: Callable[[str], str] | None = None,
    prebuilt: dict[str, list[tuple[str, Any]]] | None = None,
) -> list[str]:
    """Log the static shapes of one bicycle below ``root`` (``/world/<label>``).

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log.
    root : str
        The bicycle's entity (its bodies are ``root/<body>``).
    geometry : dict
        From :func:`body_geometry`; the world's own entry (``""``) is skipped here.
    flywheel : str, optional
        The flywheel body, which gets a mark (see :func:`flywheel_mark`).
    entity_of : callable, optional
        ``body name -> entity path``; default ``root/<body>``.
    prebuilt : dict, optional
        :func:`body_archetypes` of ``geometry``, to log several bicycles without rebuilding.

    Returns
    -------
    list of str
        The entity paths written.
    """
    archetypes = prebuilt if prebuilt is not None else body_archetypes(geometry, flywheel=flywheel)
    written = []
    for body, items in archetypes.items():
        path = entity_of(body) if entity_of is not None else f"{root}/{body}"
        written += log_archetypes(rec, path, items)
    return written


def log_world_geometry(
    rec: rr.RecordingStream,
    root: str,
    geometry: dict[str, list[GeomShape]],
    *,
    cover: np.ndarray | None = None,
) -> list[str]:
    """Log the world body's own geoms (the ground) once, static, below ``root``.

    Parameters
    ----------
    cover : ndarray, shape (K, 3), optional
        Points (the bicycles' places) that a finite ground plane is widened to reach, with a
        1 m margin, so that every bicycle of a row stands on it.
    """
    shapes = list(geometry.get("", []))
    if cover is not None and len(cover):
        points = np.asarray(cover, dtype=np.float64).reshape(-1, 3)
        for i, shape in enumerate(shapes):
            if shape.kind != "plane":
                continue
            reach = np.max(np.abs(points[:, :2] - shape.pos_m[:2]), axis=0) + _PLANE_MARGIN_M
            size = shape.size_m.copy()
            size[:2] = np.maximum(np.where(size[:2] > 0, size[:2], 5.0), reach)
            shapes[i] = replace(shape, size_m=size)
    return _log_shapes(rec, root, shapes) if shapes else []
