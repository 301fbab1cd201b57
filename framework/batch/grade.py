"""Grading a run by ground truth, in the worker that ran it.

The skills never see :class:`~reparto.framework.world.GroundTruth`; the
grader wraps the backend the runner drives and reads truth after every step:
the least clearance between the base footprint (the robot's
``footprint_xy_m`` rectangle at the true pose) and the scene's geometry
(walls, furniture, table parts below the base's top, obstacles present at
that time); a clearance of 0 is contact. (The simulator's contact test is
not used: a parcel carried on the base's platform touches the base.) When
the run ends it keeps the final robot and object poses, which :func:`grade`
turns into the run's grades.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..world import Pose2D, wrap_angle


def rectangle_corners(pose: Pose2D, size_xy_m: tuple[float, float]) -> np.ndarray:
    """The 4 corners (4x2, counter-clockwise, world frame) of a rectangle of
    ``size_xy_m`` centred on ``pose``."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    hx, hy = size_xy_m[0] / 2, size_xy_m[1] / 2
    local = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)])
    return local @ np.array([[c, s], [-s, c]]) + (pose.x, pose.y)


def _point_segment_m(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-18), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def polygon_clearances_m(poly: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Distance (m) from the convex polygon ``poly`` (K x 2) to each convex
    polygon in ``others`` (N x M x 2); 0 where they overlap (separating-axis
    test over both polygons' edge normals)."""
    if len(others) == 0:
        return np.zeros(0)
    a0, a1 = poly, np.roll(poly, -1, axis=0)
    b0, b1 = others, np.roll(others, -1, axis=1)
    d_ab = _point_segment_m(poly[None, :, None, :], b0[:, None], b1[:, None]).min(axis=(1, 2))
    d_ba = _point_segment_m(others[:, :, None, :], a0[None, None], a1[None, None]).min(axis=(1, 2))
    dist = np.minimum(d_ab, d_ba)
    edges = np.concatenate([np.broadcast_to(a1 - a0, (len(others),) + poly.shape), b1 - b0], axis=1)
    axes = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)  # N x (K+M) x 2
    pa = np.einsum("nad,kd->nak", axes, poly)
    pb = np.einsum("nad,nmd->nam", axes, others)
    separated = (pa.max(axis=2) < pb.min(axis=2)) | (pb.max(axis=2) < pa.min(axis=2))
    return np.where(separated.any(axis=1), dist, 0.0)


def bounding_circles(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre (N x 2, m) and radius (N, m) of a circle around each polygon
    of ``corners`` (N x M x 2): the vertices' mean and farthest vertex."""
    if len(corners) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    centres = corners.mean(axis=1)
    return centres, np.linalg.norm(corners - centres[:, None], axis=-1).max(axis=1)


def could_be_nearer(
    xy_m, radius_m: float, centres: np.ndarray, radii: np.ndarray, least_m: float, margin_m: float = 1e-6
) -> np.ndarray:
    """Which polygons (bounding circles ``centres``, ``radii``) may lie
    nearer than ``least_m`` to a shape inside the circle (``xy_m``,
    ``radius_m``): the circles' gap is a lower bound of the true distance,
    so the others cannot lower a running minimum of ``least_m``. The grader
    computes exact clearances only for these (most of the scene is far)."""
    gap = np.hypot(centres[:, 0] - xy_m[0], centres[:, 1] - xy_m[1]) - radii - radius_m
    return gap < least_m + margin_m


def obstacle_boxes(scene, t_s: float, below_z_m: float) -> list:
    """Boxes the base can hit at mission time ``t_s``: walls, furniture,
    table parts and obstacles (those events have added and not removed)
    whose bottom is below ``below_z_m``."""
    obstacles = {o.name: o for o in scene.obstacles}
    for ev in scene.events:
        if ev.at_s <= t_s + 1e-9:
            if ev.kind == "add_obstacle" and ev.obstacle is not None:
                obstacles[ev.obstacle.name] = ev.obstacle
            elif ev.kind == "remove_obstacle":
                obstacles.pop(ev.name, None)
    return [b for b in scene.static_boxes() + list(obstacles.values()) if b.base_z_m < below_z_m]


class GradedBackend:
    """Wraps a simulated backend: passes the runner's calls through and
    watches ground truth after every step (see the module docstring)."""

    def __init__(self, inner, scene):
        self.inner, self.world, self.truth, self.scene = inner, inner.world, inner.truth, scene
        robot = inner.world.robot()
        self._footprint = tuple(robot.footprint_xy_m)
        self._base_radius_m = math.hypot(*self._footprint) / 2
        self._centres, self._radii = np.zeros((0, 2)), np.zeros(0)
        self._top_z_m = float(robot.T_base_platform[2, 3])
        self._boxes_at: float | None = None
        self._corners = np.zeros((0, 4, 2))
        self._event_times = sorted(ev.at_s for ev in scene.events if ev.kind != "kidnap")
        self.min_clearance_m = math.inf
        self.contact = False
        self.final_pose: Pose2D | None = None
        self.final_objects: dict[str, np.ndarray] = {}
        self._watch(0.0)

    def _watch(self, t_s: float) -> None:
        due = [t for t in self._event_times if t <= t_s + 1e-9]
        stamp = due[-1] if due else -1.0
        if stamp != self._boxes_at:  # the scene's obstacles changed
            self._boxes_at = stamp
            self._corners = np.array([b.corners_xy() for b in obstacle_boxes(self.scene, t_s, self._top_z_m)]).reshape(
                -1, 4, 2
            )
            self._centres, self._radii = bounding_circles(self._corners)
        pose = self.truth.robot_pose()
        near = could_be_nearer((pose.x, pose.y), self._base_radius_m, self._centres, self._radii, self.min_clearance_m)
        base = rectangle_corners(pose, self._footprint)
        clear = polygon_clearances_m(base, self._corners[near])
        if len(clear):
            self.min_clearance_m = min(self.min_clearance_m, float(clear.min()))
            self.contact = self.contact or bool(clear.min() <= 0.0)

    def step(self, dt_s: float) -> None:
        self.inner.step(dt_s)
        self._watch(self.inner.world.time_s())

    def telemetry(self):
        return self.inner.telemetry()

    def close(self) -> None:
        self.final_pose = self.truth.robot_pose()
        self.final_objects = self.truth.object_poses()
        self.inner.close()


def parcel_on_table(objects: dict[str, np.ndarray], scene, parcel: int, table: str, tol_z_m: float = 0.02) -> bool:
    """Ground truth: parcel ``parcel`` rests on ``table``'s top (its centre
    over the top, at parcel-half-height above it within ``tol_z_m``)."""
    T = objects.get(f"parcel_{parcel}")
    t = scene.tables.get(table)
    if T is None or t is None:
        return False
    (cx, cy), (sx, sy) = t.center_xy_m, t.size_xy_m
    x, y, z = T[0, 3], T[1, 3], T[2, 3]
    on_top = abs(z - (t.height_m + scene.parcel_size_m / 2)) < tol_z_m
    return bool(on_top and abs(x - cx) <= sx / 2 and abs(y - cy) <= sy / 2)


@dataclass
class Grades:
    """A run's grades. ``success``: the tree succeeded and every grade passed."""

    success: bool
    delivered: bool | None
    arrived: bool | None
    final_error_m: float | None
    min_clearance_m: float | None
    contact: bool
    failed: str
    """Which grade failed (``outcome``, ``delivered``, ``arrived``, ``clearance``, ``contact``), or ''."""

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def grade(status: str, backend: GradedBackend, expect: dict[str, Any]) -> Grades:
    """Grades from the final truth; ``expect`` has its ``${...}`` resolved."""
    scene = backend.scene
    delivered = None
    if expect.get("delivered"):
        delivered = all(
            parcel_on_table(backend.final_objects, scene, int(d["parcel"]), str(d["table"]))
            for d in expect["delivered"]
        )
    arrived, err_m = None, None
    if expect.get("arrived"):
        goal = scene.locations.get(expect["arrived"])
        pose = backend.final_pose
        if goal is None or pose is None:
            arrived = False
        else:
            err_m = math.hypot(pose.x - goal.x, pose.y - goal.y)
            arrived = err_m <= float(expect.get("arrive_tol_m", 0.05)) and abs(
                wrap_angle(pose.yaw - goal.yaw)
            ) <= math.radians(float(expect.get("arrive_tol_deg", 3.0)))
    clearance = backend.min_clearance_m if math.isfinite(backend.min_clearance_m) else None
    limit = float(expect.get("min_clearance_m", 0.0))
    failed = ""
    if status != "SUCCESS":
        failed = "outcome"
    elif backend.contact:
        failed = "contact"
    elif clearance is not None and clearance < limit:
        failed = "clearance"
    elif delivered is False:
        failed = "delivered"
    elif arrived is False:
        failed = "arrived"
    return Grades(not failed, delivered, arrived, err_m, clearance, backend.contact, failed)
