"""Grading helpers for the world tests (they may read ground truth: they
grade the backend, they are not skills)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from reparto.framework.sim import youbot as yb
from reparto.framework.world import Pose2D
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[2]
OFFICE_PATH = ROOT / "scenes" / "office.yaml"


def ik_tool_down(p_armbase, q0=(0.0, 0.5, 1.0, 1.5, 0.0)):
    """Numerical IK (grading aid): tool at ``p_armbase`` pointing down, q5 = 0.
    Returns (q, worst residual)."""

    def res(q):
        T = yb.arm_fk(q)
        return np.concatenate([T[:3, 3] - p_armbase, 0.3 * (T[:3, 2] - [0.0, 0.0, -1.0]), [0.3 * q[4]]])

    sol = least_squares(res, q0, bounds=(yb.ARM_LOWER_RAD, yb.ARM_UPPER_RAD))
    return sol.x, float(np.abs(sol.fun).max())


def ray_box_distance(o, d, box) -> float:
    """2D distance along unit ray (o, d) to a yawed box footprint (inf if missed)."""
    c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
    ox, oy = o[0] - box.center_xy_m[0], o[1] - box.center_xy_m[1]
    lo = np.array([c * ox + s * oy, -s * ox + c * oy])
    ld = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    half = np.array(box.size_xyz_m[:2]) / 2
    t0, t1 = -math.inf, math.inf
    for k in range(2):
        if abs(ld[k]) < 1e-12:
            if abs(lo[k]) > half[k]:
                return math.inf
            continue
        a, b = (-half[k] - lo[k]) / ld[k], (half[k] - lo[k]) / ld[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    if t1 < max(t0, 0.0):
        return math.inf
    return t0 if t0 >= 0 else math.inf


def expected_ranges(boxes, T_world_laser: Pose2D, angles, height_m, range_max):
    """What the scene geometry implies a perfect laser reads."""
    boxes = [b for b in boxes if b.base_z_m <= height_m <= b.top_z_m]
    out = np.full(len(angles), math.inf)
    for i, a in enumerate(angles):
        d = (math.cos(T_world_laser.yaw + a), math.sin(T_world_laser.yaw + a))
        r = min((ray_box_distance((T_world_laser.x, T_world_laser.y), d, b) for b in boxes), default=math.inf)
        out[i] = r if r <= range_max else math.inf
    return out
