"""A* route planning on an occupancy grid.

The thesis binarized the scene, dilated it so routes keep clear of walls,
built one networkx node per free pixel and ran A* on that graph. Here the
same search runs directly on the grid array, compiled with numba:

* **Inflation**: a cell is blocked when its centre is within the robot's
  radius plus a margin of an obstacle cell's centre (one
  ``cv2.distanceTransform``: the morphological dilation by a disc, exact).
* **Search**: A* over 8-connected cells (step 1 or sqrt(2) cells, no
  cutting of blocked corners) with the Euclidean heuristic, which is
  admissible and consistent, so the cost is the grid optimum.
* **Shortcutting**: the cell path is reduced to waypoints joined by straight
  segments whose supercover stays in unblocked cells, so the clearance of
  the inflation is kept.

The thesis' method (networkx on the pixel graph) is the benchmark's
baseline, in bench/_planner_baselines.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numba
import numpy as np
from reparto.framework.world import OccupancyMap, Pose2D

SQRT2 = math.sqrt(2.0)


def inflate(occupied: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centre is within ``radius_cells`` (cell units) of an
    occupied cell's centre; occupied cells themselves included."""
    free = (~occupied).astype(np.uint8)
    dist = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return dist <= radius_cells


# --------------------------------------------------------------------------
# A*
#
# The search runs on the grid padded by one blocked cell on every side, so
# a neighbour is one flat-index offset away and never out of bounds; the
# open list is a binary heap of (f, cell) in two preallocated arrays (no
# Python tuples, hole sifting instead of swaps); a cell's g is read from the
# g array when it is popped, so stale duplicates cost only their pop. The
# heap is allocated once at its bound and never reassigned: a reassigned
# array in the loop costs reference counting on every iteration (measured:
# 1.4 ms -> 0.9 ms across the office).


_D_ROW = np.array([1, -1, 0, 0, 1, 1, -1, -1], dtype=np.int64)
_D_COL = np.array([0, 0, 1, -1, 1, -1, 1, -1], dtype=np.int64)


@numba.njit(cache=True, inline="always")
def _heap_push(hf, hn, size, f, node):
    # sift the hole up from the end, then drop the entry in
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if f < hf[p]:
            hf[i] = hf[p]
            hn[i] = hn[p]
            i = p
        else:
            break
    hf[i] = f
    hn[i] = node
    return size + 1


@numba.njit(cache=True, inline="always")
def _heap_pop(hf, hn, size):
    # removes the root: the last entry sifts down from the root's hole
    size -= 1
    f = hf[size]
    node = hn[size]
    i = 0
    while True:
        m = 2 * i + 1
        if m >= size:
            break
        if m + 1 < size and hf[m + 1] < hf[m]:
            m += 1
        if hf[m] < f:
            hf[i] = hf[m]
            hn[i] = hn[m]
            i = m
        else:
            break
    hf[i] = f
    hn[i] = node
    return size


@numba.njit(cache=True)
def _astar(blocked, extra, use_extra, sr, sc, gr, gc):  # noqa: C901 - one numba kernel, kept whole for speed
    rows, cols = blocked.shape
    pc = cols + 2
    n = (rows + 2) * pc
    # cell state, flat over the padded grid: 0 open/unseen, 1 wall, 2 closed
    state = np.ones(n, dtype=np.uint8)
    for r in range(rows):
        base = (r + 1) * pc + 1
        for c in range(cols):
            state[base + c] = 1 if blocked[r, c] else 0
    # neighbour offsets: 4 straight, then 4 diagonal with their two side cells
    off = np.empty(8, dtype=np.int64)
    side_a = np.zeros(8, dtype=np.int64)
    side_b = np.zeros(8, dtype=np.int64)
    for k in range(8):
        off[k] = _D_ROW[k] * pc + _D_COL[k]
        side_a[k] = _D_COL[k]  # (r, c + dc)
        side_b[k] = _D_ROW[k] * pc  # (r + dr, c)
    sq2 = math.sqrt(2.0)
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    start = (sr + 1) * pc + sc + 1
    goal = (gr + 1) * pc + gc + 1
    gr1 = gr + 1
    gc1 = gc + 1
    cap = 8 * rows * cols + 1  # a push follows a strict g decrease: at most 8 per expanded cell
    hf = np.empty(cap)
    hn = np.empty(cap, dtype=np.int32)
    g[start] = 0.0
    size = _heap_push(hf, hn, 0, math.sqrt((gr - sr) ** 2 + (gc - sc) ** 2), start)
    found = False
    while size > 0:
        cur = hn[0]
        size = _heap_pop(hf, hn, size)
        if state[cur] == 2:
            continue
        state[cur] = 2
        if cur == goal:
            found = True
            break
        gcur = g[cur]  # the best g pushed for cur: its first pop is its smallest f
        r = cur // pc
        c = cur - r * pc
        for k in range(8):
            nxt = cur + off[k]
            if state[nxt] != 0:
                continue
            if k >= 4:
                if state[cur + side_a[k]] == 1 or state[cur + side_b[k]] == 1:
                    continue
                step = sq2
            else:
                step = 1.0
            if use_extra:
                r0 = r + _D_ROW[k] - 1
                step *= 1.0 + extra[r0, c + _D_COL[k] - 1]
            ng = gcur + step
            if ng < g[nxt]:
                g[nxt] = ng
                parent[nxt] = cur
                dr = gr1 - (r + _D_ROW[k])
                dc = gc1 - (c + _D_COL[k])
                size = _heap_push(hf, hn, size, ng + math.sqrt(dr * dr + dc * dc), nxt)
    if not found:
        return np.empty((0, 2), dtype=np.int64), np.inf
    length = 1
    cur = goal
    while cur != start:
        cur = parent[cur]
        length += 1
    path = np.empty((length, 2), dtype=np.int64)
    cur = goal
    for i in range(length - 1, -1, -1):
        r = cur // pc
        path[i, 0] = r - 1
        path[i, 1] = cur - r * pc - 1
        cur = parent[cur]
    return path, g[goal]


_NO_EXTRA = np.zeros((1, 1))


def astar(
    blocked: np.ndarray, start_rc: tuple[int, int], goal_rc: tuple[int, int], extra_cost: np.ndarray | None = None
) -> tuple[np.ndarray, float]:
    """Optimal 8-connected cell path ``K x 2`` (row, col) from start to goal
    and its cost in cells; ``(empty, inf)`` when there is none. Diagonal
    steps may not cut a blocked corner. ``extra_cost`` (>= 0 per cell, same
    shape) makes a step into a cell cost ``step * (1 + extra_cost[cell])``;
    the Euclidean heuristic stays admissible, so the path stays optimal."""
    blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
    (sr, sc), (gr, gc) = start_rc, goal_rc
    if blocked[sr, sc] or blocked[gr, gc]:
        return np.empty((0, 2), dtype=np.int64), math.inf
    if extra_cost is None:
        return _astar(blocked, _NO_EXTRA, False, int(sr), int(sc), int(gr), int(gc))
    extra = np.ascontiguousarray(extra_cost, dtype=np.float64)
    if extra.shape != blocked.shape or (extra < 0).any():
        raise ValueError("extra_cost must be a non-negative array of the grid's shape")
    return _astar(blocked, extra, True, int(sr), int(sc), int(gr), int(gc))


def path_cost_cells(path: np.ndarray) -> float:
    """Length of a polyline of cells, in cells."""
    if len(path) < 2:
        return 0.0
    return float(np.hypot(*np.diff(path.astype(float), axis=0).T).sum())


# --------------------------------------------------------------------------
# line of sight and shortcutting


@numba.njit(cache=True)
def _segment_clear(blocked, r0, c0, r1, c1):
    # supercover traversal (Amanatides-Woo) between cell centres
    rows, cols = blocked.shape
    r, c = r0, c0
    dr = r1 - r0
    dc = c1 - c0
    sr = 1 if dr > 0 else -1
    sc = 1 if dc > 0 else -1
    adr = abs(dr)
    adc = abs(dc)
    t_max_r = 0.5 / adr if adr > 0 else np.inf
    t_max_c = 0.5 / adc if adc > 0 else np.inf
    t_d_r = 1.0 / adr if adr > 0 else np.inf
    t_d_c = 1.0 / adc if adc > 0 else np.inf
    if blocked[r, c]:
        return False
    while r != r1 or c != c1:
        if abs(t_max_r - t_max_c) < 1e-12:
            # passing exactly through a corner: both side cells must be free
            if blocked[r + sr, c] or blocked[r, c + sc]:
                return False
            r += sr
            c += sc
            t_max_r += t_d_r
            t_max_c += t_d_c
        elif t_max_r < t_max_c:
            r += sr
            t_max_r += t_d_r
        else:
            c += sc
            t_max_c += t_d_c
        if r < 0 or r >= rows or c < 0 or c >= cols or blocked[r, c]:
            return False
    return True


def line_of_sight(blocked: np.ndarray, a_rc, b_rc) -> bool:
    """Whether every cell the straight segment between two cell centres
    touches is unblocked."""
    return bool(
        _segment_clear(
            np.ascontiguousarray(blocked, dtype=np.bool_), int(a_rc[0]), int(a_rc[1]), int(b_rc[0]), int(b_rc[1])
        )
    )


@numba.njit(cache=True)
def _shortcut_keep(blocked, path):
    # indices of the kept cells: from each kept cell, the farthest later
    # cell in line of sight (a compiled loop: in Python, the ~400 calls of
    # _segment_clear a route across the office makes cost ~1 ms)
    n = path.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    k = 1
    i = 0
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not _segment_clear(blocked, path[i, 0], path[i, 1], path[j, 0], path[j, 1]):
            j -= 1
        keep[k] = j
        k += 1
        i = j
    return keep[:k]


def shortcut(blocked: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight reduction: from each kept cell, jump to the
    farthest later cell of the path it can see. Keeps first and last."""
    if len(path) <= 2:
        return path.copy()
    b = np.ascontiguousarray(blocked, dtype=np.bool_)
    return path[_shortcut_keep(b, np.ascontiguousarray(path, dtype=np.int64))]


# --------------------------------------------------------------------------
# planning in metres


def drop_sub_cell_ends(start_xy, mid_xy: list, goal_xy, cell_m: float, clear) -> list:
    """The waypoints ``mid_xy`` between start and goal without a first one
    closer than ``cell_m`` to the start and a last one closer than
    ``cell_m`` to the goal.

    The cell path begins and ends at cell centres, up to half a diagonal
    from the continuous start and goal poses: left in, such a waypoint makes
    a hop of a few centimetres in an arbitrary direction, which a tracker
    facing its travel direction turns to face (issue 10: 94 deg for a 2.9
    cm hop, the base then swept a door frame). The neighbour beyond it was
    in line of sight of the dropped cell; ``clear(p, q)`` (world points)
    must confirm the straight leg from the start (to the goal) that
    replaces the hop, else the waypoint is kept."""
    mid = list(mid_xy)
    while mid and math.dist(start_xy, mid[0]) < cell_m and clear(start_xy, mid[1] if len(mid) > 1 else goal_xy):
        mid.pop(0)
    while mid and math.dist(goal_xy, mid[-1]) < cell_m and clear(mid[-2] if len(mid) > 1 else start_xy, goal_xy):
        mid.pop()
    return mid


@dataclass(frozen=True)
class PlanResult:
    """A planned route. ``reason`` is None on success, else ``no_path`` (a
    goal off the map or in an obstacle is one too) or ``start_in_obstacle``."""

    route: list[Pose2D]
    cost_m: float
    """Length of the route polyline, metres."""
    grid_cost_m: float
    """A* cost of the cell path, metres (narrow-band steps weighted)."""
    reason: str | None = None
    detail: str = ""


class GridPlanner:
    """Plans collision-free routes for a round robot on an occupancy map.

    ``radius_m`` is the robot's footprint radius plus the safety margin:
    route cells keep at least that from every obstacle cell. Start and goal
    may lie inside the inflation band (a robot parked close to a table) as
    long as they keep ``contact_radius_m`` from obstacles: they are joined
    in a straight line to the nearest cell with full clearance.

    Narrow passages (``narrow_radius_m``, e.g. half the footprint width plus
    a margin): a base that faces along its route needs only that much
    clearance to the side, so cells between ``narrow_radius_m`` and
    ``radius_m`` from obstacles are allowed at ``1 + narrow_cost`` times the
    step cost. The route takes them only where there is no wide way (a
    crate narrowing a corridor) or the wide way is much longer, and the
    shortcutting may not widen its use of them.
    """

    def __init__(
        self,
        occ: OccupancyMap,
        radius_m: float,
        contact_radius_m: float | None = None,
        snap_max_m: float = 0.6,
        narrow_radius_m: float | None = None,
        narrow_cost: float = 4.0,
        straight_m: float = 0.35,
    ):
        self.map = occ
        self.radius_m = float(radius_m)
        self.contact_radius_m = float(contact_radius_m if contact_radius_m is not None else 0.5 * radius_m)
        self.snap_max_m = snap_max_m
        self.narrow_radius_m = None if narrow_radius_m is None else min(float(narrow_radius_m), self.radius_m)
        self.narrow_cost = float(narrow_cost)
        self.straight_m = float(straight_m)
        self.occupied = occ.occupied.copy()
        if occ.unknown is not None:
            self.occupied |= occ.unknown
        self._mapped = self.occupied.copy()
        self._extra_cells = np.zeros(0, dtype=np.int64)
        self._inflate()

    def _inflate(self) -> None:
        res = self.map.resolution_m
        self.blocked = inflate(self.occupied, self.radius_m / res)
        # where a base could not turn in place even with the margin eaten by
        # the grid (half a cell to the obstacle edge, half a diagonal off the
        # cell centre): start and goal there get their straight legs
        self.tight = inflate(self.occupied, self.radius_m / res + 1.5)
        self.contact_blocked = inflate(self.occupied, self.contact_radius_m / res)
        if self.narrow_radius_m is not None:
            self.narrow_blocked = inflate(self.occupied, self.narrow_radius_m / res)
            self.band = self.blocked & ~self.narrow_blocked
        else:
            self.narrow_blocked = self.blocked
            self.band = np.zeros_like(self.blocked)

    def add_obstacles(self, points_xy: np.ndarray) -> int:
        """Mark world points (metres, ``K x 2``) as occupied, re-inflate;
        returns how many cells were new."""
        pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            return 0
        r, c = self.map.world_to_cell(pts[:, 0], pts[:, 1])
        ok = (r >= 0) & (r < self.occupied.shape[0]) & (c >= 0) & (c < self.occupied.shape[1])
        r, c = r[ok], c[ok]
        new = int((~self.occupied[r, c]).sum())
        self.occupied[r, c] = True
        if new:
            self._inflate()
        return new

    @property
    def unmapped_cells(self) -> int:
        """Cells occupied by obstacles the map does not have."""
        return len(self._extra_cells)

    def set_obstacles(self, points_xy) -> int:
        """Make the unmapped obstacles exactly ``points_xy`` (metres, ``K x
        2``; empty forgets them all), re-inflating only when the set of
        cells changed; returns how many cells they occupy beyond the map."""
        pts = np.asarray(points_xy if points_xy is not None else [], dtype=float).reshape(-1, 2)
        r, c = self.map.world_to_cell(pts[:, 0], pts[:, 1])
        ok = (r >= 0) & (r < self.occupied.shape[0]) & (c >= 0) & (c < self.occupied.shape[1])
        cells = np.unique(np.ravel_multi_index((r[ok], c[ok]), self.occupied.shape))
        cells = cells[~self._mapped.flat[cells]]
        if not np.array_equal(cells, self._extra_cells):
            self._extra_cells = cells
            self.occupied = self._mapped.copy()
            self.occupied.flat[cells] = True
            self._inflate()
        return len(cells)

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        r, c = self.map.world_to_cell(x, y)
        r, c = int(r), int(c)
        if 0 <= r < self.occupied.shape[0] and 0 <= c < self.occupied.shape[1]:
            return r, c
        return None

    def _snap(self, rc: tuple[int, int], blocked: np.ndarray | None = None) -> tuple[int, int] | None:
        """Nearest cell free on ``blocked`` (default: full clearance) visible
        from ``rc`` on the contact grid."""
        blocked = self.blocked if blocked is None else blocked
        if not blocked[rc]:
            return rc
        k = int(math.ceil(self.snap_max_m / self.map.resolution_m))
        r0, c0 = rc
        rows, cols = blocked.shape
        rr, cc = np.mgrid[max(0, r0 - k) : min(rows, r0 + k + 1), max(0, c0 - k) : min(cols, c0 + k + 1)]
        ok = ~blocked[rr, cc]
        if not ok.any():
            return None
        d = np.hypot(rr - r0, cc - c0)
        d[~ok] = np.inf
        for i in np.argsort(d, axis=None)[: min(200, int(ok.sum()))]:
            if not np.isfinite(d.flat[i]) or d.flat[i] > k:
                break
            cand = (int(rr.flat[i]), int(cc.flat[i]))
            if line_of_sight(self.contact_blocked, rc, cand):
                return cand
        return None

    def _shortcut_grid(self, cells: np.ndarray) -> np.ndarray:
        """Where shortcut segments may not go: the full inflation, except
        the narrow-band cells within one cell of the A* path itself."""
        if self.narrow_radius_m is None:
            return self.blocked
        on_path = np.zeros_like(self.blocked)
        on_path[cells[:, 0], cells[:, 1]] = True
        near_path = cv2.dilate(on_path.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        return self.narrow_blocked | (self.band & ~near_path)

    def _straight_out(
        self, pose: Pose2D, rc: tuple[int, int], sign: float
    ) -> tuple[tuple[float, float], tuple[int, int]] | None:
        """The point ``straight_m`` along ``sign`` x the pose's heading, if it
        has full clearance and the straight line to it keeps the contact
        clearance (the base can drive it without turning)."""
        x = pose.x + sign * self.straight_m * math.cos(pose.yaw)
        y = pose.y + sign * self.straight_m * math.sin(pose.yaw)
        p_rc = self.cell_of(x, y)
        if p_rc is None or self.blocked[p_rc] or not line_of_sight(self.contact_blocked, rc, p_rc):
            return None
        return (x, y), p_rc

    def plan(self, start: Pose2D, goal: Pose2D) -> PlanResult:
        """Route from ``start`` to ``goal``: world poses, the first the start,
        the last the goal with its yaw, intermediate ones heading along the
        segment that arrives at them.

        The goal is reached straight along its heading from ``straight_m``
        before it wherever that point has full clearance, so the base turns
        to the goal yaw where it has room, not in a doorway or against the
        table it approaches; a start close to obstacles (within the
        inflation radius plus 1.5 cells) is left straight along its heading, backwards if that is where the
        room is: that waypoint keeps the start's yaw, pointing against its
        segment, which asks the tracker to reverse (see
        :mod:`.path_tracking`)."""
        ends = self._search_ends(start, goal)
        if isinstance(ends, PlanResult):
            return ends
        s_snap, g_snap, out_start, into_goal = ends
        if self.narrow_radius_m is not None:
            cells, cost = astar(self.narrow_blocked, s_snap, g_snap, self.band * self.narrow_cost)
        else:
            cells, cost = astar(self.blocked, s_snap, g_snap)
        if len(cells) == 0:
            return PlanResult([], math.inf, math.inf, "no_path", "start and goal are not connected on the inflated map")
        route = self._route_along(cells, start, goal, out_start, into_goal)
        length = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(route, route[1:]))
        return PlanResult(route, length, cost * self.map.resolution_m)

    def _search_ends(self, start: Pose2D, goal: Pose2D):
        """The search's start and goal cells (snapped to full clearance, or
        the ends of the straight legs) and those legs, or the PlanResult
        that says why there are none."""
        s_rc, g_rc = self.cell_of(start.x, start.y), self.cell_of(goal.x, goal.y)
        if s_rc is None or self.contact_blocked[s_rc]:
            return PlanResult(
                [],
                math.inf,
                math.inf,
                "start_in_obstacle",
                f"start ({start.x:.2f}, {start.y:.2f}) is off the map or touches an obstacle",
            )
        if g_rc is None or self.contact_blocked[g_rc]:
            return PlanResult(
                [], math.inf, math.inf, "no_path", f"goal ({goal.x:.2f}, {goal.y:.2f}) is off the map or in an obstacle"
            )
        s_snap, g_snap = self._snap(s_rc), self._snap(g_rc)
        if self.narrow_radius_m is not None:
            s_snap = s_snap or self._snap(s_rc, self.narrow_blocked)
            g_snap = g_snap or self._snap(g_rc, self.narrow_blocked)
        out_start = into_goal = None
        if self.straight_m > 0.0 and self.tight[s_rc]:
            out_start = self._straight_out(start, s_rc, -1.0) or self._straight_out(start, s_rc, 1.0)
            if out_start is not None:
                s_snap = out_start[1]
        if self.straight_m > 0.0:
            into_goal = self._straight_out(goal, g_rc, -1.0)
            if into_goal is not None:
                g_snap = into_goal[1]
        if s_snap is None:
            return PlanResult([], math.inf, math.inf, "start_in_obstacle", "no cell with full clearance near the start")
        if g_snap is None:
            return PlanResult([], math.inf, math.inf, "no_path", "no cell with full clearance near the goal")
        return s_snap, g_snap, out_start, into_goal

    def _route_along(self, cells, start: Pose2D, goal: Pose2D, out_start, into_goal) -> list[Pose2D]:
        """The searched cells as a route of poses: shortcut, the straight
        legs' ends exactly on their heading lines, sub-cell ends and points
        closer than half a cell dropped, each vertex heading along the
        segment that arrives at it."""
        res = self.map.resolution_m
        short = shortcut(self._shortcut_grid(cells), cells)
        xs, ys = self.map.cell_to_world(short[:, 0], short[:, 1])
        mid = list(zip(map(float, xs), map(float, ys)))
        # the straight legs end exactly on the heading line (not the cell centre)
        if out_start is not None:
            mid[0] = out_start[0]
        if into_goal is not None:
            mid[-1] = into_goal[0]
        mid = drop_sub_cell_ends(
            (start.x, start.y),
            mid,
            (goal.x, goal.y),
            res,
            lambda p, q: line_of_sight(self.contact_blocked, self.cell_of(*p), self.cell_of(*q)),
        )
        pts = [(start.x, start.y)] + mid + [(goal.x, goal.y)]
        # drop points closer than half a cell to their predecessor
        dedup = [pts[0]]
        for p in pts[1:]:
            if math.hypot(p[0] - dedup[-1][0], p[1] - dedup[-1][1]) > 0.5 * res:
                dedup.append(p)
        if len(dedup) == 1:
            dedup.append((goal.x, goal.y))
        route = [Pose2D(start.x, start.y, start.yaw)]
        for i, (a, b) in enumerate(zip(dedup, dedup[1:-1])):
            yaw = math.atan2(b[1] - a[1], b[0] - a[0])
            if i == 0 and out_start is not None and b == out_start[0]:
                yaw = start.yaw  # leave straight, forwards or backwards
            route.append(Pose2D(b[0], b[1], yaw))
        route.append(Pose2D(goal.x, goal.y, goal.yaw))
        return route


def warm_up() -> float:
    """Dispatch the planner's kernels once (A* with and without a step
    cost, the line of sight, the shortcut) on a tiny map with the dtypes of
    a real plan, and return the wall seconds it took: numba loads a
    kernel's machine code on its first call in a process, which set-up
    (``plan_route``'s preload) pays instead of the first plan."""
    import time

    t0 = time.perf_counter()
    occ = np.zeros((24, 24), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[8:16, 11:13] = True
    m = OccupancyMap(occ, 0.1, Pose2D(0.0, 0.0, 0.0))
    for narrow in (None, 0.2):
        planner = GridPlanner(m, 0.3, 0.15, narrow_radius_m=narrow)
        planner.plan(Pose2D(0.5, 1.2, 0.0), Pose2D(1.9, 1.2, math.pi))
    return time.perf_counter() - t0
