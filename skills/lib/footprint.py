"""The base's rectangular footprint against the obstacles it knows of: its
clearance at a pose, and the heading it may turn to without touching them.

The planner inflates obstacles by a circle; in a narrow passage (a crate
leaving 0.6 m of a corridor for a 0.58 x 0.38 m base) it accepts cells
where only a base that faces along the passage fits. The tracker faces the
route's segment, and a segment that crosses the passage at 18 deg puts a
front corner into the wall (issue: office_blocked, 12 of 50 deliveries).
A holonomic base need not face its travel: :func:`safe_heading` keeps the
heading it turns toward where the oriented footprint keeps its clearance,
as Nav2's controllers score a trajectory by the footprint, not a circle.

Obstacles are the map's occupied cells and the points the laser recorded
(``map_obstacles``), as one distance grid (:func:`obstacle_distance_m`).
Nothing here reads ground truth.

Frames: poses ``(x_m, y_m, yaw_rad)`` in the world frame; the footprint is
centred on the base frame, ``footprint_xy_m`` = (length along x, width
along y).
"""

from __future__ import annotations

import bisect
import math

import cv2
import numpy as np
from reparto.framework.world import OccupancyMap, wrap_angle


def footprint_outline_base(footprint_xy_m: tuple[float, float], step_m: float = 0.03) -> np.ndarray:
    """Points on the footprint rectangle's perimeter, at most ``step_m``
    apart, corners included: ``K x 2`` metres in the base frame."""
    hx, hy = 0.5 * footprint_xy_m[0], 0.5 * footprint_xy_m[1]
    nx = max(1, math.ceil(2 * hx / step_m))
    ny = max(1, math.ceil(2 * hy / step_m))
    xs = np.linspace(-hx, hx, nx + 1)
    ys = np.linspace(-hy, hy, ny + 1)
    sides = [
        np.column_stack([xs, np.full_like(xs, -hy)]),
        np.column_stack([xs, np.full_like(xs, hy)]),
        np.column_stack([np.full_like(ys[1:-1], -hx), ys[1:-1]]),
        np.column_stack([np.full_like(ys[1:-1], hx), ys[1:-1]]),
    ]
    return np.vstack(sides)


def obstacle_distance_m(occ: OccupancyMap, points_xy=None) -> np.ndarray:
    """Distance (metres) from each cell's centre to the nearest occupied
    cell's edge: the map's occupied (and unknown) cells and the cells of
    ``points_xy`` (``K x 2`` world metres, e.g. ``map_obstacles``); 0 in
    an occupied cell."""
    occupied = occ.occupied.copy()
    if occ.unknown is not None:
        occupied |= occ.unknown
    pts = np.asarray(points_xy if points_xy is not None else [], dtype=float).reshape(-1, 2)
    if len(pts):
        r, c = occ.world_to_cell(pts[:, 0], pts[:, 1])
        ok = (r >= 0) & (r < occupied.shape[0]) & (c >= 0) & (c < occupied.shape[1])
        occupied[r[ok], c[ok]] = True
    d = cv2.distanceTransform((~occupied).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.maximum(0.0, d * occ.resolution_m - 0.5 * occ.resolution_m)


def distance_at_m(occ: OccupancyMap, dist_m: np.ndarray, x_m, y_m) -> np.ndarray:
    """``dist_m`` (a grid on ``occ``'s cells) interpolated bilinearly
    between cell centres at world points; 0 off the map."""
    fr = (np.asarray(y_m, dtype=float) - occ.origin.y) / occ.resolution_m - 0.5
    fc = (np.asarray(x_m, dtype=float) - occ.origin.x) / occ.resolution_m - 0.5
    rows, cols = dist_m.shape
    inside = (fr >= -0.5) & (fr <= rows - 0.5) & (fc >= -0.5) & (fc <= cols - 0.5)
    fr = np.clip(fr, 0.0, rows - 1.0)
    fc = np.clip(fc, 0.0, cols - 1.0)
    r0 = np.minimum(np.floor(fr).astype(int), rows - 2)
    c0 = np.minimum(np.floor(fc).astype(int), cols - 2)
    tr, tc = fr - r0, fc - c0
    d = (
        dist_m[r0, c0] * (1 - tr) * (1 - tc)
        + dist_m[r0 + 1, c0] * tr * (1 - tc)
        + dist_m[r0, c0 + 1] * (1 - tr) * tc
        + dist_m[r0 + 1, c0 + 1] * tr * tc
    )
    return np.where(inside, d, 0.0)


def footprint_clearances_m(
    x_m: float, y_m: float, yaws_rad: np.ndarray, outline_base: np.ndarray, occ: OccupancyMap, dist_m: np.ndarray
) -> np.ndarray:
    """Least obstacle distance (metres) of the footprint's outline at
    ``(x_m, y_m)`` for each of ``yaws_rad``; 0 where a point of it is in an
    obstacle or off the map."""
    yaws = np.atleast_1d(np.asarray(yaws_rad, dtype=float))
    c, s = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    px = x_m + c * outline_base[None, :, 0] - s * outline_base[None, :, 1]
    py = y_m + s * outline_base[None, :, 0] + c * outline_base[None, :, 1]
    return distance_at_m(occ, dist_m, px, py).min(axis=1)


def sweep_clear(clear_by_yaw: np.ndarray, i_from: int, i_to: int, min_clearance_m: float) -> bool:
    """Whether turning over a yaw grid (``clear_by_yaw[i]``: the footprint's
    clearance at yaw ``i`` of ``n`` equally spaced around the circle, metres)
    from index ``i_from`` to ``i_to`` the short way keeps ``min_clearance_m``,
    or at least never comes closer where it is already closer (a base
    already too close may turn away)."""
    n = len(clear_by_yaw)
    d = (i_to - i_from) % n
    step = 1 if d <= n // 2 else -1
    k, prev = i_from, clear_by_yaw[i_from]
    while k != i_to:
        k = (k + step) % n
        c = clear_by_yaw[k]
        if c < min_clearance_m and c < prev:
            return False
        prev = c
    return True


def choose_heading(
    yaw_now_rad: float,
    yaw_travel_rad: float,
    clear_ahead,
    clear_here_by_yaw,  # a sequence: len() and [i]
    min_clearance_m: float,
    max_offset_rad: float = math.radians(45.0),
) -> float:
    """The heading to face: the yaw closest to ``yaw_travel_rad`` (within
    ``max_offset_rad``; then the same around the opposite heading, driving
    backwards) whose footprint keeps ``min_clearance_m`` where the base is
    going (``clear_ahead(yaws) -> clearances``, metres) and that the base
    can turn to where it is without coming closer than that
    (:func:`sweep_clear` on ``clear_here_by_yaw``, the clearance at ``n``
    yaws ``2 pi i / n``). None fits: the reachable one with the most
    clearance ahead if that is more than the travel heading's, else
    ``yaw_travel_rad``, as without a guard."""
    n = len(clear_here_by_yaw)
    step = 2.0 * math.pi / n
    k = int(max_offset_rad / step)
    offsets = np.array([0] + [j * sign for j in range(1, k + 1) for sign in (1, -1)], dtype=float) * step
    cands = np.concatenate([yaw_travel_rad + offsets, yaw_travel_rad + math.pi + offsets])
    i_now = int(round((yaw_now_rad % (2 * math.pi)) / step)) % n

    def reachable(j: int) -> bool:
        return sweep_clear(clear_here_by_yaw, i_now, int(round((cands[j] % (2 * math.pi)) / step)) % n, min_clearance_m)

    # the travel heading first, alone: where it fits (most ticks near an
    # obstacle) the other candidates are never looked at
    if clear_ahead(cands[:1])[0] >= min_clearance_m and reachable(0):
        return yaw_travel_rad
    ahead = clear_ahead(cands)
    best = None
    for j in np.flatnonzero(ahead >= min_clearance_m):
        if reachable(int(j)):
            best = int(j)
            break
    if best is None:  # nothing keeps the clearance: the most clearance there is, if more than the travel heading's
        for j in np.argsort(-ahead, kind="stable"):
            if ahead[j] <= ahead[0]:
                break
            if reachable(int(j)):
                best = int(j)
                break
    return yaw_travel_rad if best is None or best == 0 else float(wrap_angle(cands[best]))


def _point_at(route_xy: np.ndarray, route_s_m: np.ndarray, s_m: float) -> tuple[float, float]:
    """The route's point at arc length ``s_m`` (clamped), as floats."""
    i = min(max(bisect.bisect_right(route_s_m, s_m) - 1, 0), len(route_s_m) - 2)
    span = float(route_s_m[i + 1] - route_s_m[i])
    t = 0.0 if span <= 0.0 else min(1.0, max(0.0, (s_m - float(route_s_m[i])) / span))
    a, b = route_xy[i], route_xy[i + 1]
    return float(a[0] + t * (b[0] - a[0])), float(a[1] + t * (b[1] - a[1]))


class _ClearanceByYaw:
    """The footprint's clearance at each yaw of a grid, computed when first
    read: a turn checked by :func:`sweep_clear` reads only the yaws it
    crosses (none when the base already faces its new heading)."""

    def __init__(self, clearance_at, yaw_grid: np.ndarray):
        self._clearance_at, self._yaw_grid = clearance_at, yaw_grid
        self._known: dict[int, float] = {}

    def __len__(self) -> int:
        return len(self._yaw_grid)

    def __getitem__(self, i: int) -> float:
        if i not in self._known:
            self._known[i] = float(self._clearance_at(self._yaw_grid[i : i + 1]))
        return self._known[i]


def _clearances_loops(xs_m, ys_m, cos_yaw, sin_yaw, outline_base, dist_m, origin_x_m, origin_y_m, resolution_m):
    # for each yaw: the least of distance_at_m over the outline placed at
    # every (x, y), with footprint_clearances_m's arithmetic in its order
    # (so the numbers are bit for bit the same; no fastmath, no FMA)
    rows, cols = dist_m.shape
    out = np.empty(cos_yaw.shape[0])
    for k in range(cos_yaw.shape[0]):
        c, s = cos_yaw[k], sin_yaw[k]
        least = np.inf
        for p in range(xs_m.shape[0]):
            for i in range(outline_base.shape[0]):
                px = xs_m[p] + c * outline_base[i, 0] - s * outline_base[i, 1]
                py = ys_m[p] + s * outline_base[i, 0] + c * outline_base[i, 1]
                fr = (py - origin_y_m) / resolution_m - 0.5
                fc = (px - origin_x_m) / resolution_m - 0.5
                if not (fr >= -0.5 and fr <= rows - 0.5 and fc >= -0.5 and fc <= cols - 0.5):
                    d = 0.0
                else:
                    fr = min(max(fr, 0.0), rows - 1.0)
                    fc = min(max(fc, 0.0), cols - 1.0)
                    r0 = min(int(math.floor(fr)), rows - 2)
                    c0 = min(int(math.floor(fc)), cols - 2)
                    tr, tc = fr - r0, fc - c0
                    d = (
                        dist_m[r0, c0] * (1 - tr) * (1 - tc)
                        + dist_m[r0 + 1, c0] * tr * (1 - tc)
                        + dist_m[r0, c0 + 1] * (1 - tr) * tc
                        + dist_m[r0 + 1, c0 + 1] * tr * tc
                    )
                if d < least:
                    least = d
        out[k] = least
    return out


_compiled = None


def _kernel():
    """:func:`_clearances_loops` compiled by numba on first use (numba is
    imported only by a run, not by ``reparto validate``)."""
    global _compiled
    if _compiled is None:
        import numba

        _compiled = numba.njit(cache=True)(_clearances_loops)
    return _compiled


def footprint_clearances_at_m(
    xs_m: np.ndarray, ys_m: np.ndarray, yaws_rad: np.ndarray, outline_base: np.ndarray, occ: OccupancyMap, dist_m
) -> np.ndarray:
    """The least :func:`footprint_clearances_m` over the places ``(xs_m[p],
    ys_m[p])`` (world metres) for each of ``yaws_rad``: the same numbers,
    compiled (the heading guard asks for them on most ticks near a wall).
    ``xs_m``, ``ys_m``: float64 arrays; the cosines and sines are numpy's,
    as in :func:`footprint_clearances_m`."""
    yaws = np.atleast_1d(np.asarray(yaws_rad, dtype=float))
    return _kernel()(
        xs_m, ys_m, np.cos(yaws), np.sin(yaws), outline_base, dist_m, occ.origin.x, occ.origin.y, occ.resolution_m
    )


def warm_up() -> float:
    """Load (or compile) the clearance kernel now, with a run's dtypes and
    layouts (the distance grid of :func:`obstacle_distance_m` is float32);
    returns the wall seconds it took. ``follow_path``'s preload calls it so
    that no tick waits for numba."""
    import time

    from reparto.framework.world import Pose2D

    t0 = time.perf_counter()
    occ = OccupancyMap(np.zeros((4, 4), dtype=bool), 0.05, Pose2D(0.0, 0.0, 0.0))
    dist = obstacle_distance_m(occ)
    outline = footprint_outline_base((0.1, 0.1))
    footprint_clearances_at_m(np.array([0.1]), np.array([0.1]), np.array([0.0, 1.0]), outline, occ, dist)
    return time.perf_counter() - t0


class HeadingGuard:
    """:func:`choose_heading` for the tracker, on one obstacle distance
    grid: the places checked are the base's position and the route's points
    ``ahead_m`` further (where it will be while it turns). Where the
    circumscribed circle keeps the clearance at all of them (most of a
    route) the travel heading stands and nothing is computed."""

    def __init__(
        self,
        occ: OccupancyMap,
        dist_m: np.ndarray,
        footprint_xy_m: tuple[float, float],
        min_clearance_m: float,
        ahead_m: tuple[float, ...] = (0.15, 0.3),
        yaw_steps: int = 120,
    ):
        self.occ, self.dist_m = occ, dist_m
        self.outline = footprint_outline_base(footprint_xy_m)
        self.radius_m = 0.5 * math.hypot(*footprint_xy_m)
        self.min_clearance_m = float(min_clearance_m)
        self.ahead_m = tuple(ahead_m)
        self.yaw_grid = 2.0 * math.pi * np.arange(yaw_steps) / yaw_steps
        # cells whose centre is within the circle's reach (plus the half
        # diagonal of a cell, for a point anywhere in it): a scalar look-up
        # per place on the route's open stretches, nothing else
        slack = occ.resolution_m * math.sqrt(0.5)
        self.near_cells = dist_m < self.radius_m + self.min_clearance_m + slack

    def _near(self, x_m: float, y_m: float) -> bool:
        """Whether the circle at ``(x_m, y_m)`` may come within the
        clearance of an obstacle (off the map: yes)."""
        r = math.floor((y_m - self.occ.origin.y) / self.occ.resolution_m)
        c = math.floor((x_m - self.occ.origin.x) / self.occ.resolution_m)
        rows, cols = self.near_cells.shape
        return not (0 <= r < rows and 0 <= c < cols) or bool(self.near_cells[r, c])

    def _clearance(self, xs: np.ndarray, ys: np.ndarray, yaws) -> np.ndarray:
        return footprint_clearances_at_m(xs, ys, yaws, self.outline, self.occ, self.dist_m)

    def __call__(
        self,
        pose,
        yaw_travel_rad: float,
        route_xy: np.ndarray,
        route_s_m: np.ndarray,
        s_m: float,
        s_max_m: float = math.inf,
    ) -> float:
        """The heading to face at ``pose`` (world ``Pose2D``) instead of
        ``yaw_travel_rad``, the base being at arc length ``s_m`` of the
        route (``route_xy``: its vertices, ``route_s_m``: their arc
        lengths), looking no further along it than ``s_max_m``."""
        places = [(pose.x, pose.y)] + [_point_at(route_xy, route_s_m, min(s_m + a, s_max_m)) for a in self.ahead_m]
        tight = [p for p in places if self._near(*p)]
        if not tight:
            return yaw_travel_rad
        xs = np.array([p[0] for p in tight], dtype=float)
        ys = np.array([p[1] for p in tight], dtype=float)
        x_here, y_here = np.array([pose.x], dtype=float), np.array([pose.y], dtype=float)
        here = _ClearanceByYaw(lambda yaw: self._clearance(x_here, y_here, yaw)[0], self.yaw_grid)
        return choose_heading(
            pose.yaw,
            yaw_travel_rad,
            lambda yaws: self._clearance(xs, ys, yaws),
            here,
            self.min_clearance_m,
        )
