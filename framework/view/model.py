"""The page's data: the log's tick model as JSON, and nothing else.

Pure functions shared by the two sources of a view (a written log, a live
run), so the page cannot tell them apart: a node is the log's
``/tree/structure`` entry, a tick the ``/tree/ticks`` body, blackboard
values are summarised as ``reparto replay`` prints them (arrays by shape and
range, never dumped), the world is what the log's world channels hold at
that moment. Poses go out as ``[x_m, y_m, yaw_rad]`` in the world frame.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .. import kinds
from ..log import frames as fr
from ..log.analysis import AttemptTracker
from ..log.replay import format_value
from ..log.selection import subsample
from ..log.values import from_json, to_json
from ..ticks import NodeInfo, TickRecord
from ..world import Pose2D

MAX_PARTICLES = 300
"""Particles sent to the page per state (the log keeps at most 200 anyway)."""
MAX_ROUTE_POINTS = 400
MAX_OBSTACLES = 500


def pose(p: Pose2D | None) -> list[float] | None:
    return None if p is None else [round(p.x, 4), round(p.y, 4), round(p.yaw, 4)]


def node_json(n: NodeInfo) -> dict[str, Any]:
    """One node as the log's structure has it (parameters summarised)."""
    return {
        "id": n.id,
        "name": n.name,
        "kind": n.kind,
        "parent": n.parent,
        "children": list(n.children),
        "skill": n.skill,
        "params": {k: format_value(v, 80) for k, v in n.params.items()},
        "source": n.source,
    }


def skill_ports(skills: Iterable[str]) -> dict[str, dict[str, list[str]]]:
    """Declared blackboard reads and writes of installed skills (none for a
    skill this installation does not have: the log still shows). Loading
    the plugins takes a second or two, so the page asks for this after
    its first drawing."""
    try:
        from ..registry import installed

        reg = installed()
    except Exception:  # noqa: BLE001 - a view without the plugins is still a view
        return {}
    out = {}
    for name in set(skills):
        if name and name in reg:
            cls = reg[name]
            out[name] = {"reads": sorted(cls.reads), "writes": sorted(cls.writes)}
    return out


def tick_json(record: TickRecord) -> dict[str, Any]:
    """A tick as ``/tree/ticks`` writes it, with its writes' keys and messages."""
    return {
        "tick": record.tick,
        "t_s": record.t_s,
        "root_status": record.root_status,
        "nodes": [{"id": n.id, "status": n.status, "feedback": n.feedback} for n in record.nodes],
        "writes": sorted(record.blackboard),
        "messages": [{"level": m.level, "source": m.source, "text": m.text} for m in record.messages],
    }


def blackboard_json(values: Mapping[str, Any], logged: bool = True) -> dict[str, str]:
    """Every key's value on one line (arrays summarised). ``logged``: the
    values came from a log; a live blackboard's are first put in the log's
    form, so both read the same."""
    if not logged:
        values = {k: from_json(to_json(v)) for k, v in values.items()}
    return {k: format_value(v, 160) for k, v in sorted(values.items())}


def site_json(site: Mapping[str, Any] | None, grid: tuple[np.ndarray, float, Pose2D] | None) -> dict[str, Any] | None:
    """Named places, tables and the map's placement (the image is served apart)."""
    if site is None and grid is None:
        return None
    out: dict[str, Any] = {"locations": {}, "tables": {}, "map": None}
    for name, p in dict((site or {}).get("locations", {})).items():
        if isinstance(p, Pose2D):
            out["locations"][name] = pose(p)
    for name, t in dict((site or {}).get("tables", {})).items():
        center = getattr(t, "place_center_xy_m", None)
        size = getattr(t, "place_size_xy_m", None)
        if center is not None:
            out["tables"][name] = {
                "center": [float(center[0]), float(center[1])],
                "size": [float(size[0]), float(size[1])] if size is not None else [0.0, 0.0],
                "approach": pose(getattr(t, "approach", None)),
            }
    if grid is not None:
        cells, res, origin = grid
        out["map"] = {
            "resolution_m": res,
            "origin": pose(origin),
            "cols": int(cells.shape[1]),
            "rows": int(cells.shape[0]),
        }
    return out


def footprint(robot_model: Iterable[Any], link: str | None = None) -> list[list[float]] | None:
    """The robot's footprint in its base frame, from its model: the
    rectangle (4 corners ``[x_m, y_m]``, counter-clockwise) that holds every
    box of the base link's visuals seen from above. ``robot_model``: the
    ``SceneUpdate`` messages of the log's ``/robot/model`` (the URDF drawn,
    :func:`~reparto.framework.log.scene3d.urdf_entities`); the estimate's
    ghost (another frame) is not the robot. ``link``: the base link (by
    default the one the log's ghost is drawn on, ``est/<base>``, else
    :func:`~reparto.framework.log.frames.robot_frames`' base). None when no
    box is there."""
    xs: list[float] = []
    ys: list[float] = []
    robot_model = list(robot_model)
    if link is None:
        ghost = [
            e.frame_id for u in robot_model for e in u.entities if e.frame_id.startswith(fr.EST_PREFIX) and e.cubes
        ]
        link = ghost[0][len(fr.EST_PREFIX) :] if ghost else fr.robot_frames().base
    for update in robot_model:
        for ent in update.entities:
            if ent.frame_id != link:
                continue
            for cube in ent.cubes:
                q, c = cube.pose.orientation, cube.pose.position
                yaw = 2.0 * math.atan2(q.z, q.w)  # boxes turned about z only (a URDF chassis)
                ca, sa = math.cos(yaw), math.sin(yaw)
                for dx in (-0.5 * cube.size.x, 0.5 * cube.size.x):
                    for dy in (-0.5 * cube.size.y, 0.5 * cube.size.y):
                        xs.append(c.x + ca * dx - sa * dy)
                        ys.append(c.y + sa * dx + ca * dy)
    if not xs:
        return None
    x0, x1, y0, y1 = (round(v, 4) for v in (min(xs), max(xs), min(ys), max(ys)))
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def map_png(cells: np.ndarray) -> bytes:
    """The occupancy grid as a grey PNG, top row = highest world y (the page
    draws it with the map's origin at its bottom-left)."""
    import cv2

    from ..log.foxglove import MAP_OCCUPIED, MAP_UNKNOWN

    img = np.full(cells.shape, 250, dtype=np.uint8)
    img[cells == MAP_OCCUPIED] = 40
    img[cells == MAP_UNKNOWN] = 185
    ok, buf = cv2.imencode(".png", img[::-1])
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()


def points(a: Any, limit: int) -> list[list[float]] | None:
    """Up to ``limit`` (x, y) rows of an array-like of points or poses."""
    if a is None:
        return None
    if isinstance(a, (list, tuple)) and a and isinstance(a[0], Pose2D):
        a = [(p.x, p.y) for p in a]
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        return None
    if arr.ndim != 2 or arr.shape[1] < 2 or not len(arr):
        return None
    return np.round(subsample(arr, limit)[:, :2], 3).tolist()


def scan_json(
    stamp_s: float, angle_min: float, angle_inc: float, ranges: Sequence[float], T_base_laser: Pose2D | None
) -> dict[str, Any]:
    """A scan in the laser frame (the page places it on the estimated pose);
    a beam without a return is -1."""
    r = np.round(np.asarray(ranges, dtype=float), 3)
    r[~np.isfinite(r)] = -1.0
    return {
        "stamp_s": stamp_s,
        "angle_min": angle_min,
        "angle_inc": angle_inc,
        "ranges": r.tolist(),
        "T_base_laser": pose(T_base_laser) or [0.0, 0.0, 0.0],
    }


class Timeline:
    """Skill bars (every attempt of every node) and markers: failures,
    replans (a planner's run after its first: a node that writes a ``route``
    port), losses of localization (a ``localized`` port written False after
    it was True), error messages (:mod:`reparto.framework.kinds`) and scene
    events (:meth:`add_event`). Fed one tick at a time, so a live run and a
    log build the same thing."""

    def __init__(self, nodes: Sequence[NodeInfo]):
        self.by_id = {n.id: n for n in nodes}
        self.tracker = AttemptTracker()
        self.markers: list[dict[str, Any]] = []
        self._planned: set[int] = set()
        self._planners = {n.id for n in kinds.writers_of(nodes, kinds.ROUTE)}
        self._localized_keys = kinds.keys_by_kind(nodes).get(kinds.LOCALIZED, ())
        self._localized = False
        self.ticks = 0

    def add(self, t: TickRecord) -> None:
        self.ticks += 1
        markers = self.markers
        for key in self._localized_keys:
            localized = t.blackboard.get(key)
            if isinstance(localized, bool):
                if self._localized and not localized:  # a loss, not the start before the first fix
                    markers.append({"t_s": t.t_s, "tick": t.tick, "kind": "lost", "text": "localization lost"})
                self._localized = localized
        for m in t.messages:
            if m.level == "ERROR":
                markers.append({"t_s": t.t_s, "tick": t.tick, "kind": "error", "text": f"{m.source}: {m.text}"})
        for v in t.nodes:  # a planner starting again is a replan
            if v.id in self._planners and v.id not in self.tracker.open:
                if v.id in self._planned:
                    text = f"replan: {self.by_id[v.id].name}"
                    markers.append({"t_s": t.t_s, "tick": t.tick, "kind": "replan", "text": text})
                self._planned.add(v.id)
        for a in self.tracker.add(t):
            if a.result == "FAILURE" and a.node in self.by_id:
                markers.append(
                    {
                        "t_s": a.end_s,
                        "tick": a.end_tick,
                        "kind": "failure",
                        "node": a.node,
                        "text": f"{self.by_id[a.node].name} failed",
                    }
                )

    def add_event(self, record: Mapping[str, Any]) -> None:
        """A scene event (its ``/events`` record: a kidnap, an obstacle
        added or removed) as a marker."""
        self.markers.append(
            {
                "t_s": record["t_s"],
                "tick": record["tick"],
                "kind": "event",
                "event": record["kind"],
                "text": record["text"],
            }
        )

    def json(self) -> dict[str, Any]:
        bars = [
            [a.node, a.start_tick, a.end_tick, round(a.start_s, 4), round(a.end_s, 4), a.result]
            for a in self.tracker.attempts()
        ]
        return {"bars": bars, "markers": sorted(self.markers, key=lambda m: m["t_s"]), "ticks": self.ticks}
