"""Occupancy maps built from scenes.

:func:`build_map` rasterizes the scene's static geometry (walls, furniture,
tables: what the map "knows") where it cuts the laser's beam plane, at 0.05 m
per cell: a cell is occupied when its centre lies inside a box's footprint.
Cells reachable from ``home`` without crossing an obstacle are free; cells
outside the building are unknown, so a global localizer does not spread
particles there. The map files themselves (ROS map_server's PNG + YAML) are
:mod:`.mapfile`'s.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .errors import Diagnostic, InputError
from .scene import Box, Scene
from .world import OccupancyMap, Pose2D

RESOLUTION_M = 0.05
MARGIN_M = 0.25

MAX_MAP_CELLS = 5_000_000
"""Most cells :func:`build_map` rasterizes (a 100 m floor at 0.05 m has 4.1 M):
a finer resolution over a large floor is refused, not allocated."""


def rasterize_boxes(
    boxes: list[Box], shape: tuple[int, int], origin: Pose2D, resolution_m: float, height_m: float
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
    """Rasterize the scene's known static geometry (not its obstacles) at
    the height of its robot's laser (what the laser can see)."""
    if scene.robot is None:
        raise ValueError(f"scene '{scene.name}' names no robot: its laser height sets the map")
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
    occ = rasterize_boxes(scene.static_boxes(), shape, origin, resolution_m, scene.robot.laser_height_m)
    seed = scene.locations["home"]
    r, c = (int(v) for v in OccupancyMap(occ, resolution_m, origin).world_to_cell(seed.x, seed.y))
    if not (0 <= r < shape[0] and 0 <= c < shape[1]) or occ[r, c]:
        raise InputError(Diagnostic(str(scene.path), 1, 1, "home is not in free space of the map"))
    reach = np.where(occ, 1, 0).astype(np.uint8)
    mask = np.zeros((shape[0] + 2, shape[1] + 2), np.uint8)
    cv2.floodFill(reach, mask, (c, r), 2, flags=4)
    unknown = reach == 0
    return OccupancyMap(occupied=occ, resolution_m=resolution_m, origin=origin, unknown=unknown)
