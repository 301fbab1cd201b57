"""Route following for a holonomic (mecanum) base, and the laser watch that
stops it in front of obstacles the map does not have.

The controller is a carrot follower that exploits holonomy: the base
translates toward a point ``lookahead_m`` ahead of its projection on the
route (world frame), while its heading is controlled separately -- toward
the direction of travel on the way, toward the goal's yaw near the end.
Speeds are capped by the limits, by ``sqrt(2 a d)`` so the base can stop at
the goal, and the commanded twist changes by at most the acceleration
limits per step. The twist is returned in the base frame.

Frames: poses are world ``(x_m, y_m, yaw_rad)``; the route is a list of
world :class:`Pose2D`; the twist ``(vx, vy, wz)`` is in the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from reparto.framework.world import BodyTwist, OccupancyMap, Pose2D, wrap_angle


@dataclass
class TrackerConfig:
    """Controller limits and gains (SI units)."""

    max_speed_m_s: float = 0.4
    max_accel_m_s2: float = 0.6
    max_yaw_rate_rad_s: float = 1.0
    max_yaw_accel_rad_s2: float = 2.0
    lookahead_m: float = 0.15
    corner_speed_m_s: float = 0.12
    """Speed at a 90 deg route corner (scaled by the turn angle), so the
    carrot does not cut corners into the inflation margin."""
    k_pos: float = 2.0
    """Proportional gain on the distance to the goal near the end, 1/s."""
    k_yaw: float = 2.5
    yaw_blend_m: float = 0.8
    """Within this remaining distance, on the last segment, the heading
    target is the goal yaw (the base turns while it drives there)."""
    goal_tol_m: float = 0.02
    goal_tol_yaw_rad: float = math.radians(1.0)
    aim_fraction: float = 0.25
    """The base stops when within this fraction of both tolerances, or once
    it has been within the tolerances for ``settle_s``. Stopping as soon as
    it is within tolerance stopped it on the tolerance's edge: the approach
    slows in proportion to the distance left (``k_pos``), so the edge is
    where it always arrives, 1.8-2 cm short along the heading with a 2 cm
    tolerance (issue 10)."""
    settle_s: float = 1.0
    face_travel: bool = True
    """Turn the base to face the travel direction on the way (so a forward
    laser sees what lies ahead)."""
    turn_in_place_rad: float = 0.6
    """With ``face_travel``: translation stops while the error to the
    travel heading exceeds this (radians) and is at full speed below half
    of it (linear between), so the base turns in place before it drives off
    instead of sweeping its corners sideways. It applies on every segment
    (not to the goal's yaw at the end), and a route
    vertex where the travel heading turns by more than this is a stop: the
    base drives to it, halts within ``vertex_tol_m`` and turns there (a
    vertex has the planner's full clearance, the base's circumscribed
    circle plus margin, so turning in place there is safe; turning while
    driving on is not: issue 10, a 169 deg turn into a door frame). 0
    turns it off."""
    vertex_tol_m: float = 0.03
    """A stop vertex counts as reached this close (metres)."""


REVERSE_RAD = math.pi - 0.1
"""An intermediate waypoint whose yaw points against its arriving segment
(within 0.1 rad of opposite) asks the base to drive that segment
backwards, facing the other way (grid_planner writes one to back a base
out of a tight spot without turning there)."""


def _clamp(x, lo, hi):
    """``x`` limited to ``[lo, hi]``: ``np.clip``'s value for one number,
    without its call overhead (several a tick)."""
    return min(max(x, lo), hi)


def polyline_lengths(pts: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each vertex, metres."""
    seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(seg)])


def project_on_polyline(pts: np.ndarray, p: np.ndarray, first_seg: int = 0) -> tuple[int, float, float]:
    """Closest point to ``p`` on segments ``first_seg..`` of the polyline:
    ``(segment index, arc length at it, distance to it)``; the first
    segment wins ties within 1e-9 m. (A tracker projects every tick:
    :class:`Polyline` keeps what this recomputes.)"""
    return Polyline(pts).project(p, first_seg)


class Polyline:
    """A route's vertices (``N x 2`` world metres) with what projecting on
    it needs, computed once: arc lengths, and each segment's midpoint and
    half length, whose bound skips segments that cannot be the closest."""

    _SKIP_MARGIN_M = 1e-6
    """A segment is skipped only when its bound beats the best by this
    much (far above the bound's rounding): the skip never changes the result."""

    def __init__(self, pts: np.ndarray):
        self.pts = pts
        self.cum = polyline_lengths(pts)
        self._seg = [(pts[i], pts[i + 1] - pts[i]) for i in range(len(pts) - 1)]
        self._seg_L2 = [float(ab @ ab) for _a, ab in self._seg]
        self._mid = 0.5 * (pts[:-1] + pts[1:])
        self._half_m = 0.5 * np.sqrt(self._seg_L2)

    def project(self, p: np.ndarray, first_seg: int = 0) -> tuple[int, float, float]:
        """As :func:`project_on_polyline`, with the same arithmetic on every
        segment it measures; a segment whose every point is farther from
        ``p`` than the best so far (``|p - mid| - half length``) is not
        measured, and could not have won."""
        cum = self.cum
        best = (first_seg, cum[first_seg], math.inf)
        lower = (np.hypot(*(p - self._mid).T) - self._half_m).tolist()
        for i in range(first_seg, len(self._seg)):
            if lower[i] > best[2] + self._SKIP_MARGIN_M:
                continue
            a, ab = self._seg[i]
            L2 = self._seg_L2[i]
            t = 0.0 if L2 < 1e-12 else _clamp(float((p - a) @ ab / L2), 0.0, 1.0)
            q = a + t * ab
            d = float(np.hypot(*(p - q)))
            if d < best[2] - 1e-9:
                best = (i, cum[i] + t * math.sqrt(L2), d)
        return best


def point_at(pts: np.ndarray, s: float, cum: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Point at arc length ``s`` (clamped) and the segment holding it
    (``cum``: :func:`polyline_lengths` of ``pts``, if already known)."""
    cum = polyline_lengths(pts) if cum is None else cum
    s = _clamp(float(s), 0.0, float(cum[-1]))
    i = _clamp(int(np.searchsorted(cum, s, side="right")) - 1, 0, max(0, len(pts) - 2))
    L = cum[i + 1] - cum[i] if len(pts) > 1 else 0.0
    t = 0.0 if L < 1e-12 else (s - cum[i]) / L
    return pts[i] + t * (pts[min(i + 1, len(pts) - 1)] - pts[i]), i


def world_to_body(vx_w: float, vy_w: float, yaw: float) -> tuple[float, float]:
    """Rotate a world-frame velocity into the base frame."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * vx_w + s * vy_w, -s * vx_w + c * vy_w


class PathTracker:
    """Follows one route; call :meth:`command` once per control step."""

    def __init__(self, route: list[Pose2D], config: TrackerConfig | None = None):
        if len(route) < 1:
            raise ValueError("empty route")
        self.route = list(route)
        self.cfg = config or TrackerConfig()
        self.pts = np.array([(p.x, p.y) for p in route], dtype=float)
        if len(self.pts) == 1:
            self.pts = np.vstack([self.pts, self.pts])
            self.route = self.route * 2
        self.line = Polyline(self.pts)
        self.cum = self.line.cum
        self.face = [self._face_heading(i) for i in range(len(self.pts) - 1)]
        self.goal = self.route[-1]
        self.seg = 0
        self.s = 0.0
        self.v_world = np.zeros(2)
        self.w = 0.0
        self.done = False
        self.within_tol_s = 0.0
        self.heading_guard = None
        """Optional ``guard(pose, yaw, route_xy, route_s_m, s_m, s_max_m) ->
        yaw``: the heading to face instead of the travel heading, looking
        along the route no further than ``s_max_m`` (the next stop vertex)
        (:class:`.footprint.HeadingGuard`)."""

    def remaining_m(self) -> float:
        """Distance left along the route from the last projection, metres."""
        return float(self.cum[-1] - self.s)

    def _face_heading(self, i: int) -> float | None:
        """The yaw the base faces on segment ``i``: along it, or against it
        on a reversing leg; None for a zero-length segment."""
        a, b = self.pts[i], self.pts[i + 1]
        if np.hypot(*(b - a)) < 1e-6:
            return None
        heading = math.atan2(b[1] - a[1], b[0] - a[0])
        if i + 1 < len(self.route) - 1 and abs(wrap_angle(self.route[i + 1].yaw - heading)) > REVERSE_RAD:
            return wrap_angle(heading + math.pi)  # a reversing leg: keep facing away from it
        return heading

    def _heading_target(self, pose: Pose2D, remaining: float) -> tuple[float, bool]:
        """``(yaw, travel)``: the yaw to face now, and whether it is the
        travel heading (else the goal's yaw). The goal's yaw is faced on the
        last segment only, within ``yaw_blend_m`` of the goal: a planner's
        straight leg into the goal makes the vertex before it the place to
        turn (it has room); turning toward the goal's yaw earlier, wherever
        0.8 m from the goal happens to be, put a corner of the base into a
        table (a SAPIEN route of the collision-free benchmark)."""
        if not self.cfg.face_travel:
            return self.goal.yaw, False
        if self.seg >= len(self.pts) - 2 and remaining <= self.cfg.yaw_blend_m:
            return self.goal.yaw, False
        face = self.face[self.seg]
        return (self.goal.yaw, False) if face is None else (face, True)

    def is_stop_vertex(self, i: int) -> bool:
        """Whether the base halts at route vertex ``i`` (an intermediate
        one) to turn in place: the faced heading turns there by more than
        ``turn_in_place_rad``."""
        cfg = self.cfg
        if not (cfg.face_travel and cfg.turn_in_place_rad > 0.0 and 0 < i < len(self.pts) - 1):
            return False
        before, after = self.face[i - 1], self.face[i]
        return before is not None and after is not None and abs(wrap_angle(after - before)) > cfg.turn_in_place_rad

    def _corner_limit(self, p: np.ndarray) -> float:
        """Speed allowed now so the base can slow to the corner speed at the
        next route vertex (by the turn angle there), or stop at it (a stop
        vertex: ``k_pos`` times the distance left, so it converges)."""
        i = self.seg + 1
        if i >= len(self.pts) - 1:
            return math.inf
        d = max(0.0, float(self.cum[i] - self.s))
        if self.is_stop_vertex(i):
            d = float(np.hypot(*(self.pts[i] - p)))
            return min(math.sqrt(2.0 * self.cfg.max_accel_m_s2 * 0.7 * d), self.cfg.k_pos * d)
        a, b, c = self.pts[i - 1], self.pts[i], self.pts[i + 1]
        h1 = math.atan2(b[1] - a[1], b[0] - a[0])
        h2 = math.atan2(c[1] - b[1], c[0] - b[0])
        turn = abs(wrap_angle(h2 - h1))
        v_corner = (
            self.cfg.max_speed_m_s
            if turn < 0.1
            else max(0.05, self.cfg.corner_speed_m_s * (math.pi / 2) / max(turn, 0.3))
        )
        return math.sqrt(v_corner**2 + 2.0 * self.cfg.max_accel_m_s2 * 0.7 * d)

    def turn_gate(self, e_yaw_rad: float) -> float:
        """Factor on the translation speed for a heading error: 1 below half
        ``turn_in_place_rad``, 0 above it, linear between."""
        cfg = self.cfg
        if not cfg.face_travel or cfg.turn_in_place_rad <= 0.0:
            return 1.0
        return min(1.0, max(0.0, 2.0 - 2.0 * abs(e_yaw_rad) / cfg.turn_in_place_rad))

    def command(self, pose: Pose2D, dt_s: float) -> BodyTwist:
        """The base-frame twist for this step, given the estimated pose."""
        cfg = self.cfg
        p = np.array([pose.x, pose.y])
        seg, s, _ = self.line.project(p, self.seg)
        # never move backwards along the route (loops stay monotone)
        if s >= self.s - 1e-9:
            self.seg, self.s = seg, s
        # a stop vertex: reached when the base is there; it then faces the next segment
        nxt = self.seg + 1
        if self.is_stop_vertex(nxt) and float(np.hypot(*(self.pts[nxt] - p))) < cfg.vertex_tol_m:
            self.seg, self.s = nxt, float(self.cum[nxt])
        remaining = self.remaining_m()
        goal_xy = self.pts[-1]
        d_goal = float(np.hypot(*(goal_xy - p)))
        e_yaw_goal = wrap_angle(self.goal.yaw - pose.yaw)
        within = d_goal < cfg.goal_tol_m and abs(e_yaw_goal) < cfg.goal_tol_yaw_rad
        self.within_tol_s = self.within_tol_s + dt_s if within else 0.0
        arrived = within and (
            (d_goal < cfg.aim_fraction * cfg.goal_tol_m and abs(e_yaw_goal) < cfg.aim_fraction * cfg.goal_tol_yaw_rad)
            or self.within_tol_s >= cfg.settle_s
        )
        if arrived and not self.v_world.any() and self.w == 0.0:
            self.done = True
        if self.done:
            return BodyTwist()
        # translation: toward the carrot; near the end, toward the goal itself
        if remaining <= cfg.lookahead_m:
            target = goal_xy
        else:
            ahead = self.s + cfg.lookahead_m
            if self.is_stop_vertex(self.seg + 1):
                ahead = min(ahead, float(self.cum[self.seg + 1]))  # drive to the stop, not past it
            target, _ = point_at(self.pts, ahead, self.cum)
        to_t = target - p
        dist_t = float(np.hypot(*to_t))
        v_stop = math.sqrt(2.0 * cfg.max_accel_m_s2 * 0.7 * max(d_goal, remaining))
        speed = min(cfg.max_speed_m_s, v_stop, cfg.k_pos * max(d_goal, min(remaining, dist_t)))
        speed = min(speed, self._corner_limit(p))
        # heading: turn in place first where the error is large
        target_yaw, travel = self._heading_target(pose, remaining)
        if travel and self.heading_guard is not None:
            nxt = self.seg + 1
            s_max = float(self.cum[nxt] if self.is_stop_vertex(nxt) else self.cum[-1])  # it turns at a stop
            target_yaw = self.heading_guard(pose, target_yaw, self.pts, self.cum, self.s, s_max)
        e_yaw = wrap_angle(target_yaw - pose.yaw)
        if travel:
            speed *= self.turn_gate(e_yaw)
        v_des = np.zeros(2) if dist_t < 1e-9 or arrived else to_t / dist_t * speed
        w_stop = math.sqrt(2.0 * cfg.max_yaw_accel_rad_s2 * 0.7 * abs(e_yaw))
        w_des = 0.0 if arrived else math.copysign(min(cfg.max_yaw_rate_rad_s, w_stop, cfg.k_yaw * abs(e_yaw)), e_yaw)
        # acceleration limits
        dv = v_des - self.v_world
        n = float(np.hypot(*dv))
        lim = cfg.max_accel_m_s2 * dt_s
        if n > lim:
            dv *= lim / n
        self.v_world = self.v_world + dv
        dw = _clamp(float(w_des - self.w), -cfg.max_yaw_accel_rad_s2 * dt_s, cfg.max_yaw_accel_rad_s2 * dt_s)
        self.w += dw
        if arrived and float(np.hypot(*self.v_world)) < 1e-9:
            self.v_world[:] = 0.0
        if arrived and abs(self.w) < 1e-9:
            self.w = 0.0
        vx, vy = world_to_body(self.v_world[0], self.v_world[1], pose.yaw)
        return BodyTwist(vx, vy, self.w)


# --------------------------------------------------------------------------
# obstacles the map lacks


def scan_points_world(
    pose: Pose2D,
    ranges_m: np.ndarray,
    angles_rad: np.ndarray,
    T_base_laser: Pose2D,
    range_min_m: float,
    range_max_m: float,
) -> np.ndarray:
    """Finite beam endpoints in the world frame (``K x 2`` metres), seen
    from ``pose`` (the estimate)."""
    ok = np.isfinite(ranges_m) & (ranges_m >= range_min_m) & (ranges_m < range_max_m)
    r, a = ranges_m[ok], angles_rad[ok]
    lx = T_base_laser.x + r * np.cos(a + T_base_laser.yaw)
    ly = T_base_laser.y + r * np.sin(a + T_base_laser.yaw)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return np.column_stack([pose.x + c * lx - s * ly, pose.y + s * lx + c * ly])


def unmapped(points_xy: np.ndarray, occ: OccupancyMap, dist_m: np.ndarray, min_dist_m: float) -> np.ndarray:
    """Mask of points farther than ``min_dist_m`` from every mapped obstacle
    (``dist_m``: distance-to-obstacle grid of ``occ``, metres). Points off
    the map count as mapped (nothing to plan around there)."""
    r, c = occ.world_to_cell(points_xy[:, 0], points_xy[:, 1])
    inside = (r >= 0) & (r < dist_m.shape[0]) & (c >= 0) & (c < dist_m.shape[1])
    out = np.zeros(len(points_xy), dtype=bool)
    out[inside] = dist_m[r[inside], c[inside]] > min_dist_m
    return out


def far_from_points(points_xy: np.ndarray, known_xy: np.ndarray, min_dist_m: float) -> np.ndarray:
    """Mask of ``points_xy`` (``N x 2``, metres) farther than ``min_dist_m``
    from every point of ``known_xy`` (``K x 2``)."""
    points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    known_xy = np.asarray(known_xy, dtype=float).reshape(-1, 2)
    if len(known_xy) == 0 or len(points_xy) == 0:
        return np.ones(len(points_xy), dtype=bool)
    d2 = ((points_xy[:, None, :] - known_xy[None, :, :]) ** 2).sum(axis=2)
    return d2.min(axis=1) > min_dist_m**2


def points_on_route_ahead(
    points_xy: np.ndarray, route_xy: np.ndarray, s_from_m: float, ahead_m: float, half_width_m: float
) -> np.ndarray:
    """Mask of points within ``half_width_m`` of the route between arc
    lengths ``s_from_m`` and ``s_from_m + ahead_m``."""
    if len(points_xy) == 0:
        return np.zeros(0, dtype=bool)
    cum = polyline_lengths(route_xy)
    s_to = s_from_m + ahead_m
    hit = np.zeros(len(points_xy), dtype=bool)
    for i in range(len(route_xy) - 1):
        if cum[i + 1] < s_from_m or cum[i] > s_to:
            continue
        a, b = route_xy[i], route_xy[i + 1]
        ab = b - a
        L = float(np.hypot(*ab))
        if L < 1e-9:
            continue
        u = ab / L
        t0 = max(0.0, s_from_m - cum[i])
        t1 = min(L, s_to - cum[i])
        rel = points_xy - a
        along = rel @ u
        across = np.abs(rel @ np.array([-u[1], u[0]]))
        # a capsule around the piece [t0, t1] of the segment
        t = np.clip(along, t0, t1)
        d = np.hypot(along - t, across)
        hit |= d <= half_width_m
    return hit


def stopping_distance_m(speed_m_s: float, accel_m_s2: float) -> float:
    """Distance to brake from ``speed_m_s`` at ``accel_m_s2``."""
    return speed_m_s * speed_m_s / (2.0 * accel_m_s2)
