"""Planar geometry of footprints: oriented rectangles in the world frame.

Small pure functions the scene checks use to answer "does the robot standing
here overlap a wall?" or "do these two tables overlap?" from the scene's
geometry alone, without a simulator. Metres and radians; a rectangle is its
centre ``(x_m, y_m)``, its size ``(sx_m, sy_m)`` along its own axes and its
yaw about z.
"""

from __future__ import annotations

import math

import numpy as np

TOUCH_M = 1e-6
"""Rectangles that merely touch (overlap by less than this) do not overlap."""


def rect_corners(center_xy_m: tuple[float, float], size_xy_m: tuple[float, float], yaw_rad: float) -> np.ndarray:
    """The 4 x 2 corners of a rectangle, counter-clockwise."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    hx, hy = size_xy_m[0] / 2, size_xy_m[1] / 2
    local = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)])
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center_xy_m, dtype=float)


def convex_overlap(a: np.ndarray, b: np.ndarray, touch_m: float = TOUCH_M) -> bool:
    """Whether two convex polygons (N x 2 corners, in order) overlap by more
    than ``touch_m``, by the separating axis theorem."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for ex, ey in edges:
            norm = math.hypot(ex, ey)
            if norm == 0.0:
                continue
            axis = np.array([-ey, ex]) / norm
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() + touch_m or pb.max() <= pa.min() + touch_m:
                return False
    return True


def point_in_rect(
    point_xy_m: tuple[float, float], center_xy_m: tuple[float, float], size_xy_m: tuple[float, float], yaw_rad: float
) -> bool:
    """Whether a point lies inside (or on the edge of) a rectangle."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    dx, dy = point_xy_m[0] - center_xy_m[0], point_xy_m[1] - center_xy_m[1]
    u, v = c * dx + s * dy, -s * dx + c * dy
    return abs(u) <= size_xy_m[0] / 2 and abs(v) <= size_xy_m[1] / 2
