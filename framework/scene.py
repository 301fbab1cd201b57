"""The scene format: a site (walls, furniture, tables, parcels, named
places) and the events that change it during a run.

A scene is YAML (docs/scenes.md is the reference) loaded with the
position-keeping loader of :mod:`.yamlsrc`, so every mistake is reported as
``path:line:col: error: ...``. Geometry is in the world frame, metres; poses
in YAML are ``[x_m, y_m, yaw_deg]`` (degrees, for people), in the model
:class:`~reparto.framework.world.Pose2D` with radians.

A variant scene (``extends: office``) inherits every section of its base and
replaces those it gives; fault scenes use it to add ``obstacles`` (things
the map does not know) and ``events`` (kidnap the robot, add or remove an
obstacle at a given sim time).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import Diagnostic, InputError
from .mapfile import load_map
from .planar import convex_overlap, rect_corners
from .resources import maps_dir, scenes_dir
from .robot import RobotDescription, load_robot, shipped_robots
from .world import Pose2D, SiteInfo, TableInfo
from .yamlsrc import Loc, YList, YMap, load_yaml, loc_of, read_text

SIDES = {"north": (0.0, 1.0), "south": (0.0, -1.0), "east": (1.0, 0.0), "west": (-1.0, 0.0)}
"""Table sides: the outward normal of each edge."""

TABLE_TOP_THICKNESS_M = 0.03
TABLE_PEDESTAL_INSET_M = 0.04
MAX_FLOOR_M = 100.0
"""Longest floor side: at the map's 0.05 m per cell a floor of at most
100 x 100 m makes a map of at most 2020 x 2020 cells (4.1 M)."""
DEFAULT_APPROACH_GAP_M = 0.03
DEFAULT_PARCEL_DEPTH_M = 0.06

EVENT_KINDS = ("kidnap", "add_obstacle", "remove_obstacle")


@dataclass(frozen=True)
class Box:
    """A box standing at ``base_z_m`` above the floor, yawed about z."""

    name: str
    center_xy_m: tuple[float, float]
    size_xyz_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    base_z_m: float = 0.0
    color: tuple[float, float, float] = (0.75, 0.75, 0.72)

    @property
    def top_z_m(self) -> float:
        return self.base_z_m + self.size_xyz_m[2]

    def corners_xy(self):
        """Footprint corners (4 x 2) in the world frame, counter-clockwise."""
        return rect_corners(self.center_xy_m, self.size_xyz_m[:2], self.yaw_rad)


@dataclass(frozen=True)
class Table:
    """An axis-aligned table served from one side (``approach_from``)."""

    name: str
    center_xy_m: tuple[float, float]
    size_xy_m: tuple[float, float]
    height_m: float
    approach_from: str
    approach: Pose2D
    place_center_xy_m: tuple[float, float]
    place_size_xy_m: tuple[float, float]

    def info(self) -> TableInfo:
        return TableInfo(self.name, self.approach, self.height_m, self.place_center_xy_m, self.place_size_xy_m)

    def boxes(self) -> list[Box]:
        """The physical table: top slab and a solid pedestal under it (the
        laser sees the pedestal, so the map and the scans agree)."""
        (cx, cy), (sx, sy), h = self.center_xy_m, self.size_xy_m, self.height_m
        t, inset = TABLE_TOP_THICKNESS_M, TABLE_PEDESTAL_INSET_M
        top = Box(f"{self.name}_top", (cx, cy), (sx, sy, t), base_z_m=h - t, color=(0.62, 0.45, 0.28))
        ped = Box(f"{self.name}_pedestal", (cx, cy), (sx - 2 * inset, sy - 2 * inset, h - t), color=(0.45, 0.33, 0.22))
        return [top, ped]


@dataclass(frozen=True)
class Parcel:
    """A cube with ArUco marker ``id`` on all six faces, resting on a table."""

    id: int
    table: str
    center_xyz_m: tuple[float, float, float]
    yaw_rad: float
    size_m: float
    mass_kg: float


@dataclass(frozen=True)
class SceneEvent:
    """Something that happens to the world at ``at_s`` of sim time, unseen
    by the robot. ``kind`` is one of :data:`EVENT_KINDS`; ``pose`` for a
    kidnap, ``obstacle`` to add, ``name`` to remove. ``source`` is
    ``path:line:col`` of the event in the scene file."""

    at_s: float
    kind: str
    pose: Pose2D | None = None
    obstacle: Box | None = None
    name: str | None = None
    source: str = ""


@dataclass
class Scene:
    """A loaded scene. ``locations`` holds ``home`` (and any other named
    pose) plus each table's approach pose under the table's name."""

    name: str
    path: Path
    description: str
    floor_size_xy_m: tuple[float, float]
    wall_height_m: float
    walls: list[Box]
    furniture: list[Box]
    obstacles: list[Box]
    tables: dict[str, Table]
    parcels: dict[int, Parcel]
    locations: dict[str, Pose2D]
    events: list[SceneEvent]
    map_path: Path
    marker_length_m: float
    parcel_size_m: float
    map_source: str = ""
    """The scene file whose ``map:`` names the map (or the scene itself)."""
    map_loc: tuple[int, int] = (1, 1)
    """Line and column of that ``map:`` value."""
    robot: RobotDescription | None = None
    """The robot the scene names (``robot:``): its footprint and front set
    the approach poses and the pose checks, its laser height the map."""

    @property
    def marker_ids(self) -> set[int]:
        return set(self.parcels)

    def static_boxes(self) -> list[Box]:
        """Geometry the map knows: walls, furniture, tables."""
        out = list(self.walls) + list(self.furniture)
        for table in self.tables.values():
            out.extend(table.boxes())
        return out

    def pose_problem(
        self, pose: Pose2D, *, obstacles: bool = True, footprint_xy_m: tuple[float, float] | None = None
    ) -> str | None:
        """Why the robot cannot stand at ``pose`` (off the floor, or its
        footprint overlaps a wall, furniture, a table or, with ``obstacles``,
        an obstacle), or None. Answered from the geometry, no simulator.
        ``footprint_xy_m``: the base's length x width (default: the scene's robot's)."""
        if footprint_xy_m is None:
            if self.robot is None:
                raise ValueError(f"scene '{self.name}' names no robot: give footprint_xy_m")
            footprint_xy_m = self.robot.footprint_xy_m
        fx, fy = self.floor_size_xy_m
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
            return "is not a finite pose"
        if not (0.0 <= pose.x <= fx and 0.0 <= pose.y <= fy):
            return f"is off the floor (x 0..{fx:g} m, y 0..{fy:g} m)"
        robot = rect_corners((pose.x, pose.y), footprint_xy_m, pose.yaw)
        for name, box in self.named_boxes(obstacles):
            if convex_overlap(robot, box.corners_xy()):
                return f"puts the robot's footprint inside {name}"
        return None

    def named_boxes(self, obstacles: bool = True) -> list[tuple[str, Box]]:
        """Every box of the scene with a name for people: ``wall 3``,
        ``furniture 'sofa'``, ``table 'table_A'``, ``obstacle 'crate'``."""
        out = [(f"wall {b.name.removeprefix('wall_')}", b) for b in self.walls]
        out += [(f"furniture '{b.name}'", b) for b in self.furniture]
        out += [(f"table '{t.name}'", t.boxes()[0]) for t in self.tables.values()]
        if obstacles:
            out += [(f"obstacle '{b.name}'", b) for b in self.obstacles]
        return out

    def table_infos(self) -> dict[str, TableInfo]:
        return {name: t.info() for name, t in self.tables.items()}

    def site_info(self) -> SiteInfo:
        """Prior knowledge for the robot: the committed map and the named places."""
        return SiteInfo(
            map=load_map(self.map_path),
            locations=dict(self.locations),
            tables=self.table_infos(),
            marker_length_m=self.marker_length_m,
            parcel_size_m=self.parcel_size_m,
            extras={"scene": self.name},
        )


# --------------------------------------------------------------------------- finding scenes


def scene_search_path(mission_path: str | None) -> list[Path]:
    """Where ``scene: NAME`` is looked for, in order: next to the mission,
    ``../scenes`` from it, ``./scenes``, then ``$REPARTO_SCENE_PATH``."""
    dirs: list[Path] = []
    if mission_path and not mission_path.startswith("<"):
        here = Path(mission_path).resolve().parent
        dirs += [here, here.parent / "scenes"]
    dirs.append(Path.cwd() / "scenes")
    dirs += [Path(p) for p in os.environ.get("REPARTO_SCENE_PATH", "").split(os.pathsep) if p]
    dirs.append(scenes_dir())
    return dirs


def find_scene(name: str, mission_path: str | None) -> Path | None:
    """Resolve a mission's ``scene:`` value to a scene file, or None."""
    if name.endswith((".yaml", ".yml")) or "/" in name:
        base = Path(mission_path).resolve().parent if mission_path and not mission_path.startswith("<") else Path.cwd()
        for candidate in (base / name, Path(name)):
            if candidate.is_file():
                return candidate  # a path the user wrote: load_scene says if it is no scene
        return None
    for d in scene_search_path(mission_path):
        candidate = d / f"{name}.yaml"
        if candidate.is_file() and is_scene_file(candidate):
            return candidate
    return None


_SCENE_KEY = re.compile(r"^scene\s*:", re.M)
_MISSION_KEY = re.compile(r"^(mission|tree)\s*:", re.M)


def is_scene_file(path: Path) -> bool:
    """Whether a YAML file found by name is a scene (a top-level ``scene:``
    and no ``mission:``/``tree:``), so that ``scene: deliver_parcel`` never
    loads the mission of that name beside it."""
    try:
        text = read_text(path)
    except InputError:
        return False
    return bool(_SCENE_KEY.search(text)) and not _MISSION_KEY.search(text)


def load_scene_checked(path: str | Path):
    """Load a scene a mission will run in: its format and geometry
    (:func:`~reparto.framework.scene.load_scene`) and its map file exists,
    so that ``run`` does not fail after start-up for want of it."""
    scene = load_scene(path)
    if not scene.map_path.is_file():
        line, col = scene.map_loc
        raise InputError(
            Diagnostic(
                scene.map_source,
                line,
                col,
                f"scene '{scene.name}' has no map file {scene.map_path}",
                f"build it: reparto map build {path}",
            )
        )
    return scene


# --------------------------------------------------------------------------- loading

SCENE_KEYS = {
    "scene",
    "description",
    "extends",
    "robot",
    "map",
    "floor",
    "walls",
    "furniture",
    "obstacles",
    "tables",
    "locations",
    "parcels",
    "markers",
    "events",
}


class _Checker:
    """Typed access to YAML values with located errors, collected."""

    def __init__(self, path: str):
        self.path = path
        self.diags: list[Diagnostic] = []

    def err(self, loc: Loc, message: str, hint: str | None = None) -> None:
        self.diags.append(Diagnostic(self.path, loc.line, loc.col, message, hint))

    def mapping(self, value, loc: Loc, what: str) -> YMap | None:
        if not isinstance(value, YMap):
            self.err(loc, f"{what} must be a mapping")
            return None
        return value

    def keys(self, m: YMap, allowed: set[str], required: set[str], what: str) -> None:
        for key in m:
            if key not in allowed:
                self.err(m.key_loc(key), f"unknown key '{key}' in {what}", "allowed: " + ", ".join(sorted(allowed)))
        for key in sorted(required - set(m)):
            self.err(m.loc, f"{what} is missing '{key}'")

    def number(self, value, loc: Loc, what: str, lo: float | None = None, hi: float | None = None) -> float | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.err(loc, f"{what} must be a number, got {value!r}")
            return None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            rng = f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
            self.err(loc, f"{what} = {value} is out of range {rng}")
            return None
        return float(value)

    def vector(self, value, loc: Loc, n: int, what: str, lo: float | None = None) -> tuple[float, ...] | None:
        if not isinstance(value, list) or len(value) != n:
            self.err(loc, f"{what} must be a list of {n} numbers")
            return None
        out = []
        for i, v in enumerate(value):
            x = self.number(v, value.loc_of(i) if isinstance(value, YList) else loc, f"{what}[{i}]", lo=lo)
            if x is None:
                return None
            out.append(x)
        return tuple(out)

    def pose(self, value, loc: Loc, what: str) -> Pose2D | None:
        v = self.vector(value, loc, 3, f"{what} ([x_m, y_m, yaw_deg])")
        return None if v is None else Pose2D(v[0], v[1], math.radians(v[2]))

    def name(self, value, loc: Loc, what: str) -> str | None:
        if not isinstance(value, str) or not value.replace("_", "").isalnum():
            self.err(loc, f"{what} must be a name (letters, digits, '_'), got {value!r}")
            return None
        return value


def _box(ck: _Checker, raw, loc: Loc, what: str, default_name: str, color) -> Box | None:
    m = ck.mapping(raw, loc, what)
    if m is None:
        return None
    ck.keys(m, {"name", "center", "size", "yaw_deg", "color"}, {"center", "size"}, what)
    name = ck.name(m.get("name", default_name), m.loc_of("name"), f"{what} name")
    center = ck.vector(m.get("center"), m.loc_of("center"), 2, f"{what} center") if "center" in m else None
    size = ck.vector(m.get("size"), m.loc_of("size"), 3, f"{what} size", lo=0.01) if "size" in m else None
    yaw = ck.number(m.get("yaw_deg", 0.0), m.loc_of("yaw_deg"), f"{what} yaw_deg")
    col = ck.vector(m["color"], m.loc_of("color"), 3, f"{what} color", lo=0.0) if "color" in m else tuple(color)
    if name is None or center is None or size is None or yaw is None or col is None:
        return None
    return Box(
        name, (center[0], center[1]), (size[0], size[1], size[2]), math.radians(yaw), 0.0, (col[0], col[1], col[2])
    )


def _walls(ck: _Checker, raw, loc: Loc) -> tuple[list[Box], float]:
    m = ck.mapping(raw, loc, "walls")
    if m is None:
        return [], 0.0
    ck.keys(m, {"height_m", "thickness_m", "segments"}, {"segments"}, "walls")
    height = ck.number(m.get("height_m", 0.8), m.loc_of("height_m"), "walls height_m", lo=0.1, hi=5.0) or 0.8
    thick = ck.number(m.get("thickness_m", 0.1), m.loc_of("thickness_m"), "walls thickness_m", lo=0.02, hi=1.0) or 0.1
    segs = m.get("segments")
    out: list[Box] = []
    if not isinstance(segs, YList):
        ck.err(m.loc_of("segments"), "walls segments must be a list of [x0, y0, x1, y1]")
        return out, height
    for i, seg in enumerate(segs):
        v = ck.vector(seg, segs.loc_of(i), 4, f"wall segment {i}")
        if v is None:
            continue
        x0, y0, x1, y1 = v
        length = math.hypot(x1 - x0, y1 - y0)
        if length < 1e-6:
            ck.err(segs.loc_of(i), f"wall segment {i} has zero length")
            continue
        out.append(
            Box(
                f"wall_{i}",
                ((x0 + x1) / 2, (y0 + y1) / 2),
                (length + thick, thick, height),
                math.atan2(y1 - y0, x1 - x0),
                0.0,
                (0.88, 0.87, 0.84),
            )
        )
    return out, height


def _robot(ck: _Checker, raw, loc: Loc, given: bool) -> RobotDescription | None:
    """The robot a scene names (a shipped description under scenes/robots/);
    a scene that names none has the only one shipped."""
    known = shipped_robots()
    if not given:
        if len(known) == 1:
            return load_robot(known[0])
        ck.err(Loc(1, 1), "scene names no robot", f"add 'robot: NAME' (one of {', '.join(known)})")
        return None
    if not isinstance(raw, str) or raw not in known:
        ck.err(loc, f"unknown robot {raw!r}", f"known: {', '.join(known)}")
        return None
    return load_robot(raw)


def _table(ck: _Checker, name: str, raw, loc: Loc, front_m: float) -> Table | None:
    what = f"table '{name}'"
    m = ck.mapping(raw, loc, what)
    if m is None:
        return None
    ck.keys(
        m,
        {"center", "size", "height_m", "approach_from", "approach_gap_m", "place_size"},
        {"center", "size", "height_m", "approach_from"},
        what,
    )
    center = ck.vector(m.get("center"), m.loc_of("center"), 2, f"{what} center") if "center" in m else None
    size = ck.vector(m.get("size"), m.loc_of("size"), 2, f"{what} size", lo=0.2) if "size" in m else None
    height = (
        ck.number(m.get("height_m"), m.loc_of("height_m"), f"{what} height_m", lo=0.08, hi=0.5)
        if "height_m" in m
        else None
    )
    gap = ck.number(
        m.get("approach_gap_m", DEFAULT_APPROACH_GAP_M),
        m.loc_of("approach_gap_m"),
        f"{what} approach_gap_m",
        lo=0.0,
        hi=2.0,
    )
    side = m.get("approach_from")
    if side is not None and side not in SIDES:
        ck.err(m.loc_of("approach_from"), f"{what} approach_from must be one of {', '.join(SIDES)}, got {side!r}")
        side = None
    psize = ck.vector(m.get("place_size", [0.16, 0.08]), m.loc_of("place_size"), 2, f"{what} place_size", lo=0.02)
    if center is None or size is None or height is None or gap is None or side is None or psize is None:
        return None
    nx, ny = SIDES[side]
    half_depth = size[1] / 2 if ny else size[0] / 2
    ex, ey = center[0] + nx * half_depth, center[1] + ny * half_depth  # approach edge midpoint
    dist = front_m + gap
    approach = Pose2D(ex + nx * dist, ey + ny * dist, math.atan2(-ny, -nx))
    place_c = (ex - nx * DEFAULT_PARCEL_DEPTH_M, ey - ny * DEFAULT_PARCEL_DEPTH_M)
    place_sz = (psize[0], psize[1]) if ny else (psize[1], psize[0])
    return Table(name, (center[0], center[1]), (size[0], size[1]), height, side, approach, place_c, place_sz)


def _event(ck: _Checker, raw, loc: Loc, i: int) -> SceneEvent | None:
    what = f"event {i}"
    m = ck.mapping(raw, loc, what)
    if m is None:
        return None
    kinds = [k for k in EVENT_KINDS if k in m]
    ck.keys(m, {"at_s", *EVENT_KINDS}, {"at_s"}, what)
    if len(kinds) != 1:
        ck.err(m.loc, f"{what} must have exactly one of {', '.join(EVENT_KINDS)}")
        return None
    at = ck.number(m.get("at_s"), m.loc_of("at_s"), f"{what} at_s", lo=0.0) if "at_s" in m else None
    kind = kinds[0]
    source = f"{ck.path}:{m.loc.line}:{m.loc.col}"
    if kind == "kidnap":
        pose = ck.pose(m[kind], m.loc_of(kind), f"{what} kidnap")
        return None if at is None or pose is None else SceneEvent(at, kind, pose=pose, source=source)
    if kind == "add_obstacle":
        box = _box(ck, m[kind], m.loc_of(kind), f"{what} add_obstacle", f"event_obstacle_{i}", (0.2, 0.55, 0.3))
        return None if at is None or box is None else SceneEvent(at, kind, obstacle=box, source=source)
    name = ck.name(m[kind], m.loc_of(kind), f"{what} remove_obstacle")
    return None if at is None or name is None else SceneEvent(at, kind, name=name, source=source)


def _resolve_base(path: Path, ref: str) -> Path:
    """``extends:`` target: a path relative to the scene file, or the name of
    a scene beside it or of a shipped one (``extends: office`` in a project)."""
    cand = Path(ref)
    if cand.suffix not in (".yaml", ".yml"):
        cand = cand.with_suffix(".yaml")
    if cand.is_absolute():
        return cand
    local = Path(os.path.normpath(path.parent / cand))
    shipped = scenes_dir() / cand
    return shipped if not local.exists() and "/" not in ref and shipped.exists() else local


def _raw_sections(path: Path, depth: int = 0) -> tuple[dict[str, Any], dict[str, Path]]:
    """The scene's sections merged over its ``extends`` chain, each with the
    file it came from."""
    doc = load_yaml(path)
    if not isinstance(doc, YMap):
        loc = loc_of(doc, Loc(1, 1))
        raise InputError(Diagnostic(str(path), loc.line, loc.col, "a scene must be a mapping"))
    if "mission" in doc or "tree" in doc:
        loc = doc.key_loc("mission" if "mission" in doc else "tree")
        raise InputError(
            Diagnostic(
                str(path),
                loc.line,
                loc.col,
                "this is a mission file, not a scene",
                "a scene has 'scene: NAME' and the site's geometry (docs/scenes.md)",
            )
        )
    for key in doc:
        if key not in SCENE_KEYS:
            loc = doc.key_loc(key)
            raise InputError(
                Diagnostic(
                    str(path),
                    loc.line,
                    loc.col,
                    f"unknown scene key '{key}'",
                    "allowed: " + ", ".join(sorted(SCENE_KEYS)),
                )
            )
    sections: dict[str, Any] = {}
    origin: dict[str, Path] = {}
    if "extends" in doc:
        loc = doc.loc_of("extends")
        if not isinstance(doc["extends"], str):
            raise InputError(Diagnostic(str(path), loc.line, loc.col, "extends must be a scene name or path"))
        if depth > 8:
            raise InputError(Diagnostic(str(path), loc.line, loc.col, "extends chain too deep (a cycle?)"))
        base = _resolve_base(path, doc["extends"])
        if not base.is_file():
            raise InputError(Diagnostic(str(path), loc.line, loc.col, f"extends: no scene file {base}"))
        sections, origin = _raw_sections(base, depth + 1)
    for key, value in doc.items():
        if key != "extends":
            sections[key] = (value, doc.loc_of(key), doc.key_loc(key))
            origin[key] = path
    return sections, origin


class _Sections:
    """A scene's sections merged over its ``extends`` chain, and the
    checkers their problems go to: each section is reported in the file it
    came from, in the order the sections are read."""

    def __init__(self, path: Path):
        self.path = path
        self.sections, self.origin = _raw_sections(path)
        self.checkers: list[_Checker] = []
        self.where: dict[tuple, tuple[_Checker, Loc]] = {}
        """What the geometry checks may complain about -> (its checker, its position)."""

    def __contains__(self, key: str) -> bool:
        return key in self.sections

    def checker(self, key: str) -> _Checker:
        ck = _Checker(str(self.origin.get(key, self.path)))
        self.checkers.append(ck)
        return ck

    def get(self, key: str):
        return self.sections[key][0] if key in self.sections else None

    def loc(self, key: str) -> Loc:
        return self.sections[key][1] if key in self.sections else Loc(1, 1)

    def failed(self) -> bool:
        return any(c.diags for c in self.checkers)

    def diagnostics(self) -> list[Diagnostic]:
        return [d for c in self.checkers for d in c.diags]


def load_scene(path: str | Path) -> Scene:
    """Load and check a scene file; every problem is a located :class:`InputError`."""
    path = Path(path)
    if path.suffix not in (".yaml", ".yml") and not path.exists():
        cand = scenes_dir() / f"{path}.yaml"
        path = cand if cand.exists() else path
    s = _Sections(path)
    name, description = _name(s)
    robot = _robot(s.checker("robot"), s.get("robot"), s.loc("robot"), "robot" in s)
    floor = _floor(s)
    ck = s.checker("walls")
    walls, wall_h = _walls(ck, s.get("walls"), s.loc("walls")) if "walls" in s else ([], 0.8)
    furniture = _boxes(s, "furniture", (0.55, 0.58, 0.62))
    obstacles = _boxes(s, "obstacles", (0.2, 0.55, 0.3))
    if isinstance(s.get("obstacles"), list) and len(obstacles) == len(s.get("obstacles")):
        for i, box in enumerate(obstacles):
            s.where[("obstacle", box.name)] = (s.checkers[-1], s.get("obstacles").loc_of(i))
    tables = _tables(s, robot.front_m if robot else 0.0)
    locations = _locations(s, tables)
    marker_len, parcel_size, parcel_mass = _markers(s)
    parcels = _parcels(s, tables, parcel_size, parcel_mass)
    events = _events(s, obstacles)
    map_path = _map_path(s, name)
    scene = Scene(
        name=name or "",  # a missing name is already an error: the scene is not returned
        path=path,
        description=description,
        floor_size_xy_m=floor,
        wall_height_m=wall_h,
        walls=walls,
        furniture=furniture,
        obstacles=obstacles,
        tables=tables,
        parcels=parcels,
        locations=locations,
        events=events,
        map_path=map_path.resolve(),
        marker_length_m=marker_len,
        parcel_size_m=parcel_size,
        map_source=str(s.origin.get("map", path)),
        map_loc=(s.loc("map").line, s.loc("map").col),
        robot=robot,
    )
    if not s.failed():
        _check_geometry(scene, s.where)
    diags = s.diagnostics()
    if diags:
        raise InputError(diags)
    return scene


def _name(s: _Sections) -> tuple[str | None, str]:
    """``scene:`` (required) and ``description:``."""
    ck = s.checker("scene")
    name = ck.name(s.get("scene"), s.loc("scene"), "scene") if "scene" in s else None
    if "scene" not in s:
        ck.err(Loc(1, 1), "scene file is missing 'scene: <name>'")
    return name, str(s.get("description") or "")


def _floor(s: _Sections) -> tuple[float, float]:
    """``floor: {size: [x_m, y_m]}``, at most MAX_FLOOR_M a side."""
    ck = s.checker("floor")
    floor = (10.0, 8.0)
    if "floor" in s:
        fm = ck.mapping(s.get("floor"), s.loc("floor"), "floor")
        if fm is not None:
            ck.keys(fm, {"size"}, {"size"}, "floor")
            size = ck.vector(fm.get("size"), fm.loc_of("size"), 2, "floor size", lo=1.0)
            if size is not None and max(size) > MAX_FLOOR_M:
                ck.err(
                    fm.loc_of("size"),
                    f"floor size {list(size)} is larger than {MAX_FLOOR_M:g} m a side",
                    "the limit of a scene, whose map would be too large",
                )
            elif size is not None:
                floor = (size[0], size[1])
    return floor


def _boxes(s: _Sections, key: str, color) -> list[Box]:
    """A list section of boxes (``furniture``, ``obstacles``)."""
    ck = s.checker(key)
    raw = s.get(key)
    if raw is None:
        return []
    if not isinstance(raw, YList):
        ck.err(s.loc(key), f"{key} must be a list")
        return []
    out = []
    for i, item in enumerate(raw):
        b = _box(ck, item, raw.loc_of(i), f"{key} {i}", f"{key}_{i}", color)
        if b is not None:
            out.append(b)
    return out


def _tables(s: _Sections, front_m: float) -> dict[str, Table]:
    """``tables: {NAME: {...}}``; ``front_m``: the robot's base centre to bumper (the approach poses)."""
    ck = s.checker("tables")
    tables: dict[str, Table] = {}
    if "tables" in s:
        tm = ck.mapping(s.get("tables"), s.loc("tables"), "tables") or YMap()
        for tname, traw in tm.items():
            if ck.name(tname, tm.key_loc(tname), "table name") is None:
                continue
            t = _table(ck, tname, traw, tm.loc_of(tname), front_m)
            if t is not None:
                tables[tname] = t
                s.where[("table", tname)] = (ck, tm.loc_of(tname))
    return tables


def _locations(s: _Sections, tables: dict[str, Table]) -> dict[str, Pose2D]:
    """``locations: {NAME: [x_m, y_m, yaw_deg]}`` (``home`` required), then
    each table's approach pose under the table's name."""
    ck = s.checker("locations")
    locations: dict[str, Pose2D] = {}
    if "locations" in s:
        lm = ck.mapping(s.get("locations"), s.loc("locations"), "locations") or YMap()
        for lname, lraw in lm.items():
            if ck.name(lname, lm.key_loc(lname), "location name") is None:
                continue
            if lname in tables:
                ck.err(
                    lm.key_loc(lname),
                    f"location '{lname}' clashes with the table of that name",
                    "a table's approach pose is already a location",
                )
                continue
            p = ck.pose(lraw, lm.loc_of(lname), f"location '{lname}'")
            if p is not None:
                locations[lname] = p
                s.where[("location", lname)] = (ck, lm.loc_of(lname))
    if "home" not in locations and not ck.diags:
        ck.err(s.loc("locations"), "locations must define 'home'")
    for tname, t in tables.items():
        locations[tname] = t.approach
    return locations


def _markers(s: _Sections) -> tuple[float, float, float]:
    """``markers:``: marker side, parcel side (m) and parcel mass (kg)."""
    ck = s.checker("markers")
    marker_len, parcel_size, parcel_mass = 0.03, 0.04, 0.05
    if "markers" in s:
        mm = ck.mapping(s.get("markers"), s.loc("markers"), "markers")
        if mm is not None:
            ck.keys(mm, {"marker_length_m", "parcel_size_m", "parcel_mass_kg"}, set(), "markers")
            parcel_size = (
                ck.number(mm.get("parcel_size_m", parcel_size), mm.loc_of("parcel_size_m"), "parcel_size_m", 0.02, 0.07)
                or parcel_size
            )
            marker_len = (
                ck.number(
                    mm.get("marker_length_m", marker_len),
                    mm.loc_of("marker_length_m"),
                    "marker_length_m",
                    0.01,
                    parcel_size,
                )
                or marker_len
            )
            parcel_mass = (
                ck.number(
                    mm.get("parcel_mass_kg", parcel_mass), mm.loc_of("parcel_mass_kg"), "parcel_mass_kg", 0.005, 0.5
                )
                or parcel_mass
            )
    return marker_len, parcel_size, parcel_mass


def _parcels(s: _Sections, tables: dict[str, Table], parcel_size: float, parcel_mass: float) -> dict[int, Parcel]:
    """``parcels: [{id, table, offset, yaw_deg}]``: each on top of its table."""
    ck = s.checker("parcels")
    parcels: dict[int, Parcel] = {}
    raw = s.get("parcels")
    if raw is not None and not isinstance(raw, list):
        ck.err(s.loc("parcels"), "parcels must be a list")
        raw = []
    for i, item in enumerate(raw or []):
        m = ck.mapping(item, raw.loc_of(i), f"parcel {i}")
        if m is None:
            continue
        ck.keys(m, {"id", "table", "offset", "yaw_deg"}, {"id", "table"}, f"parcel {i}")
        pid = m.get("id")
        if isinstance(pid, bool) or not isinstance(pid, int) or not 0 <= pid < 50:
            ck.err(m.loc_of("id"), f"parcel id must be a DICT_4X4_50 marker id 0..49, got {pid!r}")
            continue
        if pid in parcels:
            ck.err(m.loc_of("id"), f"duplicate parcel id {pid}")
            continue
        tname = m.get("table")
        if tname not in tables:
            ck.err(
                m.loc_of("table"),
                f"parcel {pid}: unknown table {tname!r}",
                "known: " + ", ".join(sorted(tables)) if tables else None,
            )
            continue
        off = ck.vector(m.get("offset", [0.0, 0.0]), m.loc_of("offset"), 2, f"parcel {pid} offset")
        yaw = ck.number(m.get("yaw_deg", 0.0), m.loc_of("yaw_deg"), f"parcel {pid} yaw_deg")
        if off is None or yaw is None:
            continue
        t = tables[tname]
        nx, ny = SIDES[t.approach_from]
        lx, ly = -ny, nx  # along the edge
        x = t.place_center_xy_m[0] + lx * off[0] - nx * off[1]
        y = t.place_center_xy_m[1] + ly * off[0] - ny * off[1]
        hx, hy = t.size_xy_m[0] / 2 - parcel_size / 2, t.size_xy_m[1] / 2 - parcel_size / 2
        if abs(x - t.center_xy_m[0]) > hx or abs(y - t.center_xy_m[1]) > hy:
            ck.err(m.loc_of("offset"), f"parcel {pid} offset puts it off the top of {tname}")
            continue
        parcels[pid] = Parcel(
            pid, tname, (x, y, t.height_m + parcel_size / 2), math.radians(yaw), parcel_size, parcel_mass
        )
    return parcels


def _events(s: _Sections, obstacles: list[Box]) -> list[SceneEvent]:
    """``events:`` sorted by time; a ``remove_obstacle`` must name an
    obstacle of the scene or one an earlier event added."""
    ck = s.checker("events")
    events: list[SceneEvent] = []
    raw = s.get("events")
    if raw is not None and not isinstance(raw, list):
        ck.err(s.loc("events"), "events must be a list")
        raw = []
    obstacle_names = {b.name for b in obstacles}
    for i, item in enumerate(raw or []):
        ev = _event(ck, item, raw.loc_of(i), i)
        if ev is None:
            continue
        if ev.kind == "add_obstacle" and ev.obstacle is not None:
            obstacle_names.add(ev.obstacle.name)
        if ev.kind == "kidnap":
            s.where[("kidnap", ev.pose)] = (ck, item.loc_of("kidnap"))
        if ev.kind == "remove_obstacle" and ev.name not in obstacle_names:
            ck.err(
                item.loc_of("remove_obstacle"),
                f"remove_obstacle: no obstacle named '{ev.name}'",
                "known: " + ", ".join(sorted(obstacle_names)) if obstacle_names else "the scene has no obstacles",
            )
            continue
        events.append(ev)
    events.sort(key=lambda e: e.at_s)
    return events


def _map_path(s: _Sections, name: str | None) -> Path:
    """``map:`` relative to the file that says it; by default the shipped
    maps' ``NAME.yaml``."""
    ck = s.checker("map")
    map_path = maps_dir() / f"{name or s.path.stem}.yaml"
    if "map" in s:
        if isinstance(s.get("map"), str):
            map_path = s.origin["map"].parent / s.get("map")
        else:
            ck.err(s.loc("map"), "map must be a path to a map YAML (relative to the scene file)")
    return map_path


def _check_geometry(scene: Scene, where: dict[tuple, tuple[_Checker, Loc]]) -> None:
    """Things the robot could never do in this scene, reported where they
    are written: tables overlapping each other, a wall or furniture; a named
    pose (a location, a table's approach pose, a kidnap target) off the floor
    or with the robot's footprint inside something (``home`` also clear of
    the obstacles, since the robot starts there)."""
    fixed = [(n, b) for n, b in scene.named_boxes(obstacles=False) if not n.startswith("table ")]
    seen: list[Table] = []
    for key, (ck, loc) in where.items():
        kind, name = key
        if kind != "table":
            continue
        table = scene.tables[name]
        top = table.boxes()[0].corners_xy()
        for other in seen:
            if convex_overlap(top, other.boxes()[0].corners_xy()):
                ck.err(loc, f"table '{name}' overlaps table '{other.name}'")
        for what, box in fixed:
            if convex_overlap(top, box.corners_xy()):
                ck.err(loc, f"table '{name}' overlaps {what}")
        seen.append(table)
        problem = scene.pose_problem(table.approach, obstacles=False)
        if problem:
            ck.err(
                loc,
                f"the approach pose of table '{name}' ({_pose_text(table.approach)}) {problem}",
                "move the table or change approach_from / approach_gap_m",
            )
    for key, (ck, loc) in where.items():
        kind, name = key
        if kind == "location":
            problem = scene.pose_problem(scene.locations[name], obstacles=False)
            if problem:
                ck.err(loc, f"location '{name}' {problem}")
        elif kind == "obstacle" and "home" in scene.locations:
            home = scene.locations["home"]
            box = next(b for b in scene.obstacles if b.name == name)
            footprint = scene.robot.footprint_xy_m if scene.robot else (0.0, 0.0)
            if convex_overlap(rect_corners((home.x, home.y), footprint, home.yaw), box.corners_xy()):
                ck.err(loc, f"obstacle '{name}' stands where the robot starts, on location 'home' ({_pose_text(home)})")
        elif kind == "kidnap":
            problem = scene.pose_problem(name)
            if problem:
                ck.err(loc, f"the kidnap target {_pose_text(name)} {problem}")


def _pose_text(pose: Pose2D) -> str:
    return f"[{pose.x:g}, {pose.y:g}, {math.degrees(pose.yaw):g}]"
