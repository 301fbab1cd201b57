"""Occupancy maps built from scenes, in ROS map_server format.

:func:`build_map` rasterizes the scene's static geometry (walls, furniture,
tables: what the map "knows") where it cuts the laser's beam plane, at 0.05 m
per cell: a cell is occupied when its centre lies inside a box's footprint.
Cells reachable from ``home`` without crossing an obstacle are free; cells
outside the building are unknown, so a global localizer does not spread
particles there. :func:`save_map` writes ``NAME.png`` + ``NAME.yaml``
(trinary mode: 0 occupied, 254 free, 205 unknown; PNG row 0 is the top,
i.e. the largest y); :func:`load_map` reads any such pair back into a
:class:`~reparto.framework.world.OccupancyMap`.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import yaml

from .errors import Diagnostic, InputError
from .scene import Box, Scene
from .world import OccupancyMap, Pose2D
from .yamlsrc import load_yaml

RESOLUTION_M = 0.05
MARGIN_M = 0.25
LASER_HEIGHT_M = 0.04
"""Height of the youBot laser's beam plane above the floor (see sim.youbot)."""

FREE, OCCUPIED, UNKNOWN = 254, 0, 205
MAX_MAP_CELLS = 5_000_000
"""Most cells :func:`build_map` rasterizes (a 100 m floor at 0.05 m has 4.1 M):
a finer resolution over a large floor is refused, not allocated."""


def rasterize_boxes(
    boxes: list[Box], shape: tuple[int, int], origin: Pose2D, resolution_m: float, height_m: float = LASER_HEIGHT_M
) -> np.ndarray:
    """Boolean grid (row 0 = lowest y): cells whose centre is inside a box
    footprint, for boxes that cut the plane ``z = height_m``."""
    rows, cols = shape
    ys = origin.y + (np.arange(rows) + 0.5) * resolution_m
    xs = origin.x + (np.arange(cols) + 0.5) * resolution_m
    X, Y = np.meshgrid(xs, ys)
    occ = np.zeros(shape, dtype=bool)
    for b in boxes:
        if not (b.base_z_m <= height_m <= b.top_z_m):
            continue
        c, s = math.cos(b.yaw_rad), math.sin(b.yaw_rad)
        u = c * (X - b.center_xy_m[0]) + s * (Y - b.center_xy_m[1])
        v = -s * (X - b.center_xy_m[0]) + c * (Y - b.center_xy_m[1])
        occ |= (np.abs(u) <= b.size_xyz_m[0] / 2) & (np.abs(v) <= b.size_xyz_m[1] / 2)
    return occ


def build_map(scene: Scene, resolution_m: float = RESOLUTION_M) -> OccupancyMap:
    """Rasterize the scene's known static geometry (not its obstacles)."""
    fx, fy = scene.floor_size_xy_m
    origin = Pose2D(-MARGIN_M, -MARGIN_M, 0.0)
    shape = (int(round((fy + 2 * MARGIN_M) / resolution_m)), int(round((fx + 2 * MARGIN_M) / resolution_m)))
    if shape[0] * shape[1] > MAX_MAP_CELLS:
        raise InputError(
            Diagnostic(
                str(scene.path),
                1,
                1,
                f"a map of {shape[1]} x {shape[0]} cells at {resolution_m:g} m is more than {MAX_MAP_CELLS:,} cells",
                "use a coarser --resolution",
            )
        )
    occ = rasterize_boxes(scene.static_boxes(), shape, origin, resolution_m)
    seed = scene.locations["home"]
    r, c = (int(v) for v in OccupancyMap(occ, resolution_m, origin).world_to_cell(seed.x, seed.y))
    if not (0 <= r < shape[0] and 0 <= c < shape[1]) or occ[r, c]:
        raise InputError(Diagnostic(str(scene.path), 1, 1, "home is not in free space of the map"))
    reach = np.where(occ, 1, 0).astype(np.uint8)
    mask = np.zeros((shape[0] + 2, shape[1] + 2), np.uint8)
    cv2.floodFill(reach, mask, (c, r), 2, flags=4)
    unknown = reach == 0
    return OccupancyMap(occupied=occ, resolution_m=resolution_m, origin=origin, unknown=unknown)


def map_image(m: OccupancyMap) -> np.ndarray:
    """The trinary PNG image (row 0 = top = largest y)."""
    img = np.full(m.shape, FREE, np.uint8)
    if m.unknown is not None:
        img[m.unknown] = UNKNOWN
    img[m.occupied] = OCCUPIED
    return np.flipud(img).copy()


def save_map(m: OccupancyMap, yaml_path: str | Path, built_from: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.png`` and ``<stem>.yaml`` (ROS map_server); returns
    both paths. ``built_from`` (a scene's name) is kept in the YAML, so a
    later build knows the file is that scene's map (map_server ignores it)."""
    yaml_path = Path(yaml_path)
    png_path = yaml_path.with_suffix(".png")
    yaml_path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(png_path), map_image(m), [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError(f"cannot write {png_path}")
    meta = {
        "image": png_path.name,
        "mode": "trinary",
        "resolution": float(m.resolution_m),
        "origin": [float(m.origin.x), float(m.origin.y), float(m.origin.yaw)],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    if built_from is not None:
        meta["built_from"] = built_from
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return png_path, yaml_path


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Read a ROS map_server YAML + image into an :class:`OccupancyMap`."""
    yaml_path = Path(yaml_path)
    meta = load_yaml(yaml_path)
    p = str(yaml_path)

    def need(key):
        if not isinstance(meta, dict) or key not in meta:
            raise InputError(Diagnostic(p, 1, 1, f"map YAML is missing '{key}'"))
        return meta[key]

    image = yaml_path.parent / str(need("image"))
    res = need("resolution")
    origin = need("origin")
    if not isinstance(res, (int, float)) or res <= 0:
        raise InputError(Diagnostic(p, meta.loc_of("resolution").line, 1, "resolution must be a positive number"))
    if not isinstance(origin, list) or len(origin) != 3:
        raise InputError(Diagnostic(p, meta.loc_of("origin").line, 1, "origin must be [x, y, yaw]"))
    img = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise InputError(Diagnostic(p, meta.loc_of("image").line, 1, f"cannot read map image {image}"))
    occ_t, free_t = float(meta.get("occupied_thresh", 0.65)), float(meta.get("free_thresh", 0.196))
    prob = (255.0 - img.astype(float)) / 255.0
    if int(meta.get("negate", 0)):
        prob = 1.0 - prob
    prob = np.flipud(prob)
    occupied = prob > occ_t
    unknown = ~occupied & ~(prob < free_t)
    return OccupancyMap(
        occupied=occupied.copy(),
        resolution_m=float(res),
        origin=Pose2D(float(origin[0]), float(origin[1]), float(origin[2])),
        unknown=unknown.copy(),
    )


def map_path_for(scene: Scene) -> Path:
    return scene.map_path
