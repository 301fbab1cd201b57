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
few k-d tree queries per scan. It stays silent where the scans cannot tell
(a featureless corridor along the motion, a kidnapped robot whose scan fits
no fraction, too little motion in the window).

Frames: scan points are in the base frame at their scan's time; odometry
poses are in the odometry frame; ``delta`` is ``T_base0_base1``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from reparto.framework.world import Pose2D


def scan_points_base(ranges_m: np.ndarray, angles_rad: np.ndarray, T_base_laser: Pose2D, range_min_m: float,
                     range_max_m: float) -> np.ndarray:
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


def match_errors(prev_xy: np.ndarray, cur_xy: np.ndarray, delta: Pose2D, fractions: np.ndarray,
                 clip_m: float = 0.2) -> np.ndarray:
    """For each fraction ``a``: the mean distance (clipped at ``clip_m``)
    from the current scan's points, moved into the old base frame by ``a *
    delta``, to the old scan: to the line through the nearest old point
    where it has a normal (so sliding along a wall costs nothing: a scan
    does not see motion along a featureless wall, and point-to-point
    distances would favour no motion by the beams' sampling alone), else
    to that point."""
    from scipy.spatial import cKDTree

    prev = np.asarray(prev_xy, dtype=float).reshape(-1, 2)
    normals = scan_normals(prev)
    has_normal = np.isfinite(normals[:, 0])
    tree = cKDTree(prev)
    cur = np.asarray(cur_xy, dtype=float).reshape(-1, 2)
    out = np.empty(len(fractions))
    for i, a in enumerate(fractions):
        m = scaled_motion(delta, float(a))
        c, s = math.cos(m.yaw), math.sin(m.yaw)
        moved = np.column_stack([m.x + c * cur[:, 0] - s * cur[:, 1], m.y + s * cur[:, 0] + c * cur[:, 1]])
        d, j = tree.query(moved, distance_upper_bound=clip_m)
        near = np.isfinite(d)
        jn = j[near]
        line = has_normal[jn]
        diff = moved[near] - prev[jn]
        dn = d[near].copy()
        dn[line] = np.abs((diff[line] * normals[jn[line]]).sum(axis=1))
        out[i] = float((dn.sum() + clip_m * (len(d) - near.sum())) / max(1, len(d)))
    return out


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
    evidence_m: float = 0.01
    """The best fraction must match this much better than the full motion (metres)."""
    fit_m: float = 0.05
    """... and match well itself (a scan no fraction explains tells nothing; metres)."""
    checks: int = 3
    """Consecutive stalled comparisons needed."""


class StallWatch:
    """Feed it every new scan (with the odometry pose at its time); it says
    when the base has not moved as the odometry claims for ``checks``
    comparisons in a row."""

    FRACTIONS = np.linspace(0.0, 1.0, 11)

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
        err = match_errors(prev, points_base_xy, delta, self.FRACTIONS)
        k = int(np.argmin(err))
        stalled = (self.FRACTIONS[k] <= cfg.stall_fraction and err[-1] - err[k] >= cfg.evidence_m
                   and err[k] <= cfg.fit_m)
        self.last = MotionCheck(float(self.FRACTIONS[k]), float(err[k]), float(err[-1]), delta, stalled)
        self.in_a_row = self.in_a_row + 1 if stalled else 0
        return self.in_a_row >= cfg.checks
