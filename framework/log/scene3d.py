"""The site and the robot as Foxglove ``SceneUpdate`` entities (the 3D panel).

Pure functions from Reparto's own models to Foxglove messages:

* :func:`site_entities`: walls, furniture and tables of a
  :class:`~reparto.framework.scene.Scene` in frame ``world``; the scene's
  unmapped obstacles as their own entities (namespace ``unmapped``);
* :func:`parcel_entities`: one cube per parcel, *frame-locked* to its
  ``parcel_<id>`` frame, so it follows the parcel's /tf transform;
* :func:`event_update`: a scene event (an obstacle appearing or removed, a
  kidnap) as the entities it adds or deletes;
* :func:`recorded_obstacles`: the points the robot recorded as obstacles
  the map lacks (the port of kind ``recorded_obstacles``), as one entity;
* :func:`urdf_entities`: every visual of a URDF (boxes, cylinders,
  spheres) frame-locked to its link's frame, which /tf names after the link,
  so the robot is drawn from its URDF wherever the log puts its links.

Entity ids are stable, so a later update with the same id replaces the
entity and a deletion removes it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.ArrowPrimitive_pb2 import ArrowPrimitive
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

from . import frames as fr
from .foxglove import stamp, yaw_quaternion

OBSTACLE_POINT_M = 0.05
"""Edge of the cube drawn for each recorded obstacle point (m)."""
MAX_OBSTACLE_POINTS = 2000
"""At most this many recorded obstacle points are drawn (evenly subsampled)."""

PARCEL_RGBA = (0.85, 0.62, 0.35, 1.0)
UNMAPPED_RGBA = (0.85, 0.2, 0.2, 0.8)
RECORDED_RGBA = (1.0, 0.5, 0.0, 0.9)
EST_RGBA = (0.2, 0.6, 1.0, 0.45)


def _color(rgba: Sequence[float]) -> Color:
    r, g, b, *a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a[0] if a else 1.0)


def _pose(x: float, y: float, z: float, yaw: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=float(x), y=float(y), z=float(z)), orientation=yaw_quaternion(yaw))


def _cube(pose: Pose, size_xyz: Sequence[float], rgba) -> CubePrimitive:
    sx, sy, sz = (float(v) for v in size_xyz)
    return CubePrimitive(pose=pose, size=Vector3(x=sx, y=sy, z=sz), color=_color(rgba))


def _entity(t_s: float, ns: str, name: str, frame: str = fr.WORLD, frame_locked: bool = False, **prims) -> SceneEntity:
    return SceneEntity(timestamp=stamp(t_s), frame_id=frame, id=f"{ns}/{name}", frame_locked=frame_locked, **prims)


def box_entity(t_s: float, ns: str, box, rgba=None) -> SceneEntity:
    """A :class:`~reparto.framework.scene.Box` standing on the floor (or at ``base_z_m``)."""
    cx, cy = box.center_xy_m
    sx, sy, sz = box.size_xyz_m
    cube = _cube(_pose(cx, cy, box.base_z_m + sz / 2, box.yaw_rad), (sx, sy, sz), rgba or (*box.color, 1.0))
    return _entity(t_s, ns, box.name, cubes=[cube])


def table_entity(t_s: float, table) -> SceneEntity:
    """A table as it is built (:meth:`~reparto.framework.scene.Table.boxes`:
    top and pedestal), labelled with its name."""
    cubes = []
    for b in table.boxes():
        (cx, cy), (sx, sy, sz) = b.center_xy_m, b.size_xyz_m
        cubes.append(_cube(_pose(cx, cy, b.base_z_m + sz / 2, b.yaw_rad), (sx, sy, sz), (*b.color, 1.0)))
    (cx, cy), h = table.center_xy_m, table.height_m
    label = TextPrimitive(
        pose=_pose(cx, cy, h + 0.15),
        billboard=True,
        font_size=14.0,
        scale_invariant=True,
        color=_color((1, 1, 1, 1)),
        text=table.name,
    )
    return _entity(t_s, "tables", table.name, cubes=cubes, texts=[label])


def site_entities(t_s: float, scene) -> SceneUpdate:
    """The scene's static world: walls, furniture, tables, unmapped obstacles."""
    ents = [box_entity(t_s, "walls", b) for b in scene.walls]
    ents += [box_entity(t_s, "furniture", b) for b in scene.furniture]
    ents += [table_entity(t_s, t) for t in scene.tables.values()]
    ents += [box_entity(t_s, "unmapped", b, UNMAPPED_RGBA) for b in scene.obstacles]
    return SceneUpdate(entities=ents)


def parcel_entities(t_s: float, scene) -> SceneUpdate:
    """One cube per parcel, locked to its frame (``parcel_<id>``: the parcel's centre)."""
    ents = []
    for p in scene.parcels.values():
        s = float(p.size_m)
        label = TextPrimitive(
            pose=_pose(0, 0, s),
            billboard=True,
            font_size=12.0,
            scale_invariant=True,
            color=_color((1, 1, 1, 1)),
            text=f"parcel {p.id}",
        )
        ents.append(
            _entity(
                t_s,
                "parcels",
                str(p.id),
                frame=fr.parcel(p.id),
                frame_locked=True,
                cubes=[_cube(_pose(0, 0, 0), (s, s, s), PARCEL_RGBA)],
                texts=[label],
            )
        )
    return SceneUpdate(entities=ents)


def event_update(t_s: float, event) -> SceneUpdate:
    """A scene event as it shows in 3D: an added obstacle appears, a removed
    one disappears, a kidnap leaves a marker where the robot was put."""
    if event.kind == "add_obstacle" and event.obstacle is not None:
        return SceneUpdate(entities=[box_entity(t_s, "unmapped", event.obstacle, UNMAPPED_RGBA)])
    if event.kind == "remove_obstacle" and event.name:
        return SceneUpdate(
            deletions=[
                SceneEntityDeletion(
                    timestamp=stamp(t_s), type=SceneEntityDeletion.MATCHING_ID, id=f"unmapped/{event.name}"
                )
            ]
        )
    if event.kind == "kidnap" and event.pose is not None:
        p = event.pose
        arrow = ArrowPrimitive(
            pose=_pose(p.x, p.y, 0.05, p.yaw),
            shaft_length=0.4,
            shaft_diameter=0.04,
            head_length=0.15,
            head_diameter=0.1,
            color=_color((1.0, 0.1, 0.8, 1.0)),
        )
        text = TextPrimitive(
            pose=_pose(p.x, p.y, 0.5),
            billboard=True,
            font_size=14.0,
            scale_invariant=True,
            color=_color((1.0, 0.1, 0.8, 1.0)),
            text=f"kidnapped here at {t_s:.1f} s",
        )
        return SceneUpdate(entities=[_entity(t_s, "events", f"kidnap_{t_s:.3f}", arrows=[arrow], texts=[text])])
    return SceneUpdate()


def recorded_obstacles(t_s: float, points_xy: np.ndarray | None) -> SceneUpdate:
    """The robot's recorded obstacle points (K x 2, world), one entity; an
    empty or missing list deletes it (the mission forgot them)."""
    ent_id = "recorded/obstacles"
    a = (
        None
        if points_xy is None
        else np.asarray(points_xy, dtype=float).reshape(-1, 2)
        if np.size(points_xy) % 2 == 0
        else None
    )
    if a is None or len(a) == 0:
        return SceneUpdate(
            deletions=[SceneEntityDeletion(timestamp=stamp(t_s), type=SceneEntityDeletion.MATCHING_ID, id=ent_id)]
        )
    if len(a) > MAX_OBSTACLE_POINTS:
        a = a[np.linspace(0, len(a) - 1, MAX_OBSTACLE_POINTS).astype(int)]
    e = OBSTACLE_POINT_M
    cubes = [_cube(_pose(x, y, e / 2), (e, e, e), RECORDED_RGBA) for x, y in a.tolist()]
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp(t_s), frame_id=fr.WORLD, id=ent_id, cubes=cubes)])


# ---------------------------------------------------------------- the robot
def _floats(text: str | None, n: int, default: float = 0.0) -> list[float]:
    vals = [float(v) for v in (text or "").split()]
    return (vals + [default] * n)[:n]


def _rpy_quaternion(r: float, p: float, y: float) -> Quaternion:
    cr, sr, cp, sp, cy, sy = (
        math.cos(r / 2),
        math.sin(r / 2),
        math.cos(p / 2),
        math.sin(p / 2),
        math.cos(y / 2),
        math.sin(y / 2),
    )
    return Quaternion(
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
        w=cr * cp * cy + sr * sp * sy,
    )


def urdf_entities(
    t_s: float,
    urdf_path: str | Path,
    ns: str = "robot",
    frame_prefix: str = "",
    rgba_override: Sequence[float] | None = None,
    links: Iterable[str] | None = None,
) -> SceneUpdate:
    """The URDF's visuals, each link's as one entity locked to the frame
    ``frame_prefix + link name``. Boxes, cylinders and spheres are drawn;
    a mesh visual is skipped (the youBot's URDF has none). ``links`` limits
    the links drawn; ``rgba_override`` draws them all in one colour (the
    estimated robot's ghost)."""
    root = ET.parse(urdf_path).getroot()
    colors: dict[str, Sequence[float]] = {}
    for m in root.iter("material"):
        c, name = m.find("color"), m.get("name")
        if name and c is not None:
            colors[name] = _floats(c.get("rgba"), 4, 1.0)
    wanted = set(links) if links is not None else None
    ents = []
    for link in root.findall("link"):
        name = link.get("name", "")
        if wanted is not None and name not in wanted:
            continue
        cubes, cyls, spheres = [], [], []
        for vis in link.findall("visual"):
            o = vis.find("origin")
            xyz = _floats(o.get("xyz") if o is not None else None, 3)
            rpy = _floats(o.get("rpy") if o is not None else None, 3)
            pose = Pose(position=Vector3(x=xyz[0], y=xyz[1], z=xyz[2]), orientation=_rpy_quaternion(*rpy))
            mat = vis.find("material")
            rgba: Sequence[float] = rgba_override or colors.get(
                (mat.get("name") or "") if mat is not None else "", (0.6, 0.6, 0.6, 1.0)
            )
            c = mat.find("color") if mat is not None else None
            if rgba_override is None and c is not None:
                rgba = _floats(c.get("rgba"), 4, 1.0)
            g = vis.find("geometry")
            if g is None:
                continue
            if (b := g.find("box")) is not None:
                cubes.append(_cube(pose, _floats(b.get("size"), 3), rgba))
            elif (cy := g.find("cylinder")) is not None:
                r, length = float(cy.get("radius", 0)), float(cy.get("length", 0))
                cyls.append(
                    CylinderPrimitive(
                        pose=pose,
                        size=Vector3(x=2 * r, y=2 * r, z=length),
                        bottom_scale=1.0,
                        top_scale=1.0,
                        color=_color(rgba),
                    )
                )
            elif (sp := g.find("sphere")) is not None:
                d = 2 * float(sp.get("radius", 0))
                spheres.append(SpherePrimitive(pose=pose, size=Vector3(x=d, y=d, z=d), color=_color(rgba)))
        if cubes or cyls or spheres:
            ents.append(
                _entity(
                    t_s,
                    ns,
                    name,
                    frame=frame_prefix + name,
                    frame_locked=True,
                    cubes=cubes,
                    cylinders=cyls,
                    spheres=spheres,
                )
            )
    return SceneUpdate(entities=ents)


def urdf_joint_frames(urdf_path: str | Path) -> list[tuple[str, str, str, np.ndarray]]:
    """``(joint type, parent, child, T_parent_child)`` of every URDF joint,
    at joint position 0 (its origin)."""
    root = ET.parse(urdf_path).getroot()
    out = []
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        o = j.find("origin")
        xyz = _floats(o.get("xyz") if o is not None else None, 3)
        rpy = _floats(o.get("rpy") if o is not None else None, 3)
        q = _rpy_quaternion(*rpy)
        T = np.eye(4)
        T[:3, :3] = _quat_matrix(q.x, q.y, q.z, q.w)
        T[:3, 3] = xyz
        out.append((j.get("type", ""), parent.get("link", ""), child.get("link", ""), T))
    return out


def _quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
