"""Noticing that the base does not move as commanded: contact and stall.

When a corner of the base touches a wall, the wheels keep turning, the
wheel odometry runs on and the pose estimate follows it away (issue 10: 29
deg of heading error, then "lost"). Two checks on the laser, which sees the
world as it is, catch that early:

* **contact**: beam endpoints inside the footprint grown by a small margin
  (a reading at the laser's minimum range counts as touching the laser);
* **stall**: the scan-matched motion against the odometry's. Over a window
  (about a second) the odometry says the base moved by ``delta``; the
  current scan, moved back by a fraction ``a * delta`` (``a`` in 0..1),
  should land on the old scan for ``a = 1``. When a fraction of at most
  ``stall_fraction`` explains the scans clearly better, the base did not
  move as commanded.

The stall test compares hypotheses along the odometry's own motion only (a
one-dimensional scan matcher), so it needs no initial guess and costs a
few nearest-neighbour searches per scan. It stays silent where the scans cannot tell
(a featureless corridor along the motion, a kidnapped robot whose scan fits
no fraction, too little motion in the window).

Frames: scan points are in the base frame at their scan's time; odometry
poses are in the odometry frame; ``delta`` is ``T_base0_base1``.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from reparto.framework.world import Pose2D


def scan_points_base(
    ranges_m: np.ndarray, angles_rad: np.ndarray, T_base_laser: Pose2D, range_min_m: float, range_max_m: float
) -> np.ndarray:
    """Beam endpoints in the base frame (``K x 2`` metres) of the finite
    returns; a reading at or under ``range_min_m`` (the laser clips what is
    closer) is placed at the laser itself: something touches it."""
    r = np.asarray(ranges_m, dtype=float)
    a = np.asarray(angles_rad, dtype=float)
    ok = np.isfinite(r) & (r < range_max_m)
    r, a = np.where(r[ok] <= range_min_m, 0.0, r[ok]), a[ok]
    c, s = math.cos(T_base_laser.yaw), math.sin(T_base_laser.yaw)
    lx, ly = r * np.cos(a), r * np.sin(a)
    return np.column_stack([T_base_laser.x + c * lx - s * ly, T_base_laser.y + s * lx + c * ly])


def inside_footprint(points_base_xy: np.ndarray, footprint_xy_m: tuple[float, float], margin_m: float) -> np.ndarray:
    """Mask of base-frame points inside the footprint rectangle (centred on
    the base) grown by ``margin_m``."""
    p = np.asarray(points_base_xy, dtype=float).reshape(-1, 2)
    return (np.abs(p[:, 0]) <= footprint_xy_m[0] / 2 + margin_m) & (np.abs(p[:, 1]) <= footprint_xy_m[1] / 2 + margin_m)


def scaled_motion(delta: Pose2D, fraction: float) -> Pose2D:
    """``fraction`` of the planar motion ``delta`` (along the same arc)."""
    if abs(delta.yaw) < 1e-9:
        return Pose2D(fraction * delta.x, fraction * delta.y, 0.0)
    # a constant twist over the interval: the pose at time fraction * T
    w = delta.yaw
    # body-frame velocity v (per unit time) that integrates to delta over 1
    k = w / (2.0 * math.sin(w / 2.0))
    vx = k * (math.cos(w / 2.0) * delta.x + math.sin(w / 2.0) * delta.y)
    vy = k * (-math.sin(w / 2.0) * delta.x + math.cos(w / 2.0) * delta.y)
    th = fraction * w
    sx, cx = math.sin(th) / w, (1.0 - math.cos(th)) / w
    return Pose2D(sx * vx - cx * vy, cx * vx + sx * vy, th)


def scan_normals(points_xy: np.ndarray, max_gap_m: float = 0.15) -> np.ndarray:
    """Unit normals (``K x 2``) of a scan's points in beam order, from their
    neighbours' chord; NaN where a neighbour is missing or farther than
    ``max_gap_m`` (an edge, an isolated return)."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    n = np.full_like(p, np.nan)
    if len(p) < 3:
        return n
    chord = p[2:] - p[:-2]
    ok = (np.hypot(*(p[2:] - p[1:-1]).T) < max_gap_m) & (np.hypot(*(p[1:-1] - p[:-2]).T) < max_gap_m)
    length = np.hypot(*chord.T)
    ok &= length > 1e-9
    normal = np.column_stack([-chord[:, 1], chord[:, 0]]) / np.where(ok, length, 1.0)[:, None]
    n[1:-1][ok] = normal[ok]
    return n


def _match_errors_brute(prev, normals, cur, motions, clip_m):
    # the reference :func:`_match_errors_loops` must equal bit for bit: for
    # each motion (x, y, yaw), the mean over cur of the clipped distance of
    # the moved point to its nearest old point's line (or the point itself),
    # the nearest found by trying every old point (the first of equals)
    n_prev, n_cur = prev.shape[0], cur.shape[0]
    out = np.empty(motions.shape[0])
    clip2 = clip_m * clip_m
    for f in range(motions.shape[0]):
        mx, my, myaw = motions[f, 0], motions[f, 1], motions[f, 2]
        c, s = math.cos(myaw), math.sin(myaw)
        total = 0.0
        for i in range(n_cur):
            qx = mx + c * cur[i, 0] - s * cur[i, 1]
            qy = my + s * cur[i, 0] + c * cur[i, 1]
            best, jb = clip2, -1
            for j in range(n_prev):
                dx, dy = qx - prev[j, 0], qy - prev[j, 1]
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best, jb = d2, j
            if jb < 0:
                total += clip_m
            elif normals[jb, 0] == normals[jb, 0]:  # not NaN: a line
                total += min(clip_m, abs((qx - prev[jb, 0]) * normals[jb, 0] + (qy - prev[jb, 1]) * normals[jb, 1]))
            else:
                total += math.sqrt(best)
        out[f] = total / max(1, n_cur)
    return out


def _match_errors_loops(prev, normals, cur, motions, clip_m):
    # _match_errors_brute's numbers, the nearest old point looked for only
    # in the old points' grid cells next to the moved point's: the cells are
    # a little wider than clip_m (no rounding can hide a point within
    # clip_m two cells away), and of equally near points the first wins
    n_prev, n_cur = prev.shape[0], cur.shape[0]
    out = np.empty(motions.shape[0])
    clip2 = clip_m * clip_m
    x0 = y0 = 0.0
    nx = ny = 1
    h = clip_m * (1.0 + 1e-6)
    if n_prev:
        x0, y0 = prev[:, 0].min(), prev[:, 1].min()
        span = max(prev[:, 0].max() - x0, prev[:, 1].max() - y0)
        h = max(h, span / 512.0)  # at most 512 x 512 cells, whatever the points' spread
        nx = int((prev[:, 0].max() - x0) / h) + 1
        ny = int((prev[:, 1].max() - y0) / h) + 1
    cell = np.empty(n_prev, dtype=np.int64)
    for j in range(n_prev):
        cell[j] = int((prev[j, 1] - y0) / h) * nx + int((prev[j, 0] - x0) / h)
    order = np.argsort(cell, kind="mergesort")
    first = np.zeros(nx * ny + 1, dtype=np.int64)  # cell k's points: order[first[k]:first[k + 1]]
    for j in range(n_prev):
        first[cell[j] + 1] += 1
    for k in range(nx * ny):
        first[k + 1] += first[k]
    for f in range(motions.shape[0]):
        mx, my, myaw = motions[f, 0], motions[f, 1], motions[f, 2]
        c, s = math.cos(myaw), math.sin(myaw)
        total = 0.0
        for i in range(n_cur):
            qx = mx + c * cur[i, 0] - s * cur[i, 1]
            qy = my + s * cur[i, 0] + c * cur[i, 1]
            best, jb = clip2, -1
            gx, gy = math.floor((qx - x0) / h), math.floor((qy - y0) / h)
            for cy in range(max(0, gy - 1), min(ny, gy + 2)):
                for cx in range(max(0, gx - 1), min(nx, gx + 2)):
                    k = cy * nx + cx
                    for o in range(first[k], first[k + 1]):
                        j = order[o]
                        dx, dy = qx - prev[j, 0], qy - prev[j, 1]
                        d2 = dx * dx + dy * dy
                        if d2 < best or (d2 == best and jb >= 0 and j < jb):
                            best, jb = d2, j
            if jb < 0:
                total += clip_m
            elif normals[jb, 0] == normals[jb, 0]:  # not NaN: a line
                total += min(clip_m, abs((qx - prev[jb, 0]) * normals[jb, 0] + (qy - prev[jb, 1]) * normals[jb, 1]))
            else:
                total += math.sqrt(best)
        out[f] = total / max(1, n_cur)
    return out


_compiled = None


def _kernel():
    """The loops compiled by numba on first use (numba is imported only by
    a run, not by ``reparto validate``)."""
    global _compiled
    if _compiled is None:
        import numba

        _compiled = numba.njit(cache=True)(_match_errors_loops)
    return _compiled


def warm_up() -> float:
    """Load (or compile) the matching kernel now, on a tiny scan of a real
    run's dtypes and layouts; returns the wall seconds it took.

    numba loads a kernel's machine code from its cache on the kernel's
    first call in a process; set-up calls this (``follow_path``'s
    preload) so that no tick waits for it."""
    import time

    t0 = time.perf_counter()
    scan = np.column_stack([np.linspace(1.0, 2.0, 12), np.linspace(-1.0, 1.0, 12)])
    match_errors(scan, scan[::2], Pose2D(0.1, 0.0, 0.05), StallWatch.FRACTIONS)
    return time.perf_counter() - t0


def match_errors(
    prev_xy: np.ndarray,
    cur_xy: np.ndarray,
    delta: Pose2D,
    fractions: np.ndarray,
    clip_m: float = 0.2,
    prev_normals: np.ndarray | None = None,
) -> np.ndarray:
    """For each fraction ``a``: the mean distance (clipped at ``clip_m``)
    from the current scan's points, moved into the old base frame by ``a *
    delta``, to the old scan: to the line through the nearest old point
    where it has a normal (so sliding along a wall costs nothing: a scan
    does not see motion along a featureless wall, and point-to-point
    distances would favour no motion by the beams' sampling alone), else
    to that point (``prev_normals``: :func:`scan_normals` of the old scan,
    if already known). Nearest neighbours compiled, looked for in a grid
    of the old points with cells a little wider than ``clip_m`` (only the
    3 x 3 cells round a moved point can hold one within ``clip_m``): a
    k-d tree would bring scipy.spatial onto the run path for no gain at 240
    beams. ``clip_m`` must be positive."""
    if not clip_m > 0.0:
        raise ValueError(f"clip_m must be positive, not {clip_m}")
    prev = np.ascontiguousarray(prev_xy, dtype=float).reshape(-1, 2)
    cur = np.ascontiguousarray(cur_xy, dtype=float).reshape(-1, 2)
    normals = scan_normals(prev) if prev_normals is None else prev_normals
    motions = np.array([scaled_motion(delta, float(a)).as_array() for a in fractions], dtype=float).reshape(-1, 3)
    return _kernel()(prev, np.ascontiguousarray(normals, dtype=float), cur, motions, float(clip_m))


@functools.lru_cache(maxsize=512)
def _evenly_spaced(n: int, k: int) -> np.ndarray:
    """``k`` indices spread evenly over ``0..n-1`` (ends included), read-only."""
    idx = np.linspace(0, n - 1, k).round().astype(int)
    idx.flags.writeable = False
    return idx


@dataclass(frozen=True)
class MotionCheck:
    """One comparison of two scans ``window_s`` apart."""

    fraction: float
    """The fraction of the odometry's motion that best explains the scans."""
    error_m: float
    """Mean matching error at that fraction."""
    error_full_m: float
    """Mean matching error at the odometry's full motion."""
    odom_motion: Pose2D
    """What the odometry says the base did over the window (``T_base0_base1``)."""
    stalled: bool


@dataclass
class StallConfig:
    window_s: float = 1.0
    """Compare each scan with the one this long before (seconds)."""
    stall_fraction: float = 0.5
    """Stalled when at most this fraction of the commanded motion explains the scans."""
    min_motion_m: float = 0.08
    """Decide only when the odometry moved at least this far ...  (metres)"""
    min_turn_rad: float = 0.15
    """... or turned this much in the window (radians)."""
    evidence_m: float = 0.03
    """The best fraction must match this much better than the full motion
    (metres). A scan matches its predecessor at "no motion" a little better
    than at the true motion even where it cannot see the motion (a
    featureless corridor: about 0.8 cm, the beams sample the walls at the
    same places); a stalled base in a room gives 10-18 cm."""
    fit_m: float = 0.05
    """... and match well itself (a scan no fraction explains tells nothing; metres)."""
    checks: int = 3
    """Consecutive stalled comparisons needed."""


class StallWatch:
    """Feed it every new scan (with the odometry pose at its time); it says
    when the base has not moved as the odometry claims for ``checks``
    comparisons in a row."""

    FRACTIONS = np.linspace(0.0, 1.0, 6)
    MAX_POINTS = 60
    """Current-scan points matched (evenly spaced over the beams): the cost
    is fractions x points x old points per scan, about 0.3 ms."""

    def __init__(self, cfg: StallConfig | None = None):
        self.cfg = cfg or StallConfig()
        self.history: deque[tuple[float, Pose2D, np.ndarray]] = deque()
        self.in_a_row = 0
        self.last: MotionCheck | None = None

    def update(self, stamp_s: float, odom_pose: Pose2D, points_base_xy: np.ndarray) -> bool:
        """True once the base is stalled."""
        cfg = self.cfg
        self.history.append((stamp_s, odom_pose, np.asarray(points_base_xy, dtype=float).reshape(-1, 2)))
        # keep the newest entry at least window_s old as the reference
        while len(self.history) > 2 and stamp_s - self.history[1][0] >= cfg.window_s - 1e-9:
            self.history.popleft()
        t0, odom0, prev = self.history[0]
        if stamp_s - t0 < cfg.window_s - 1e-9 or len(prev) < 10 or len(points_base_xy) < 10:
            return False
        delta = odom0.inverse().compose(odom_pose)
        if math.hypot(delta.x, delta.y) < cfg.min_motion_m and abs(delta.yaw) < cfg.min_turn_rad:
            self.in_a_row = 0
            self.last = None
            return False
        cur = np.asarray(points_base_xy, dtype=float).reshape(-1, 2)
        if len(cur) > self.MAX_POINTS:
            cur = cur[_evenly_spaced(len(cur), self.MAX_POINTS)]
        err = match_errors(prev, cur, delta, self.FRACTIONS)
        k = int(np.argmin(err))
        stalled = self.FRACTIONS[k] <= cfg.stall_fraction and err[-1] - err[k] >= cfg.evidence_m and err[k] <= cfg.fit_m
        self.last = MotionCheck(float(self.FRACTIONS[k]), float(err[k]), float(err[-1]), delta, stalled)
        self.in_a_row = self.in_a_row + 1 if stalled else 0
        return self.in_a_row >= cfg.checks
