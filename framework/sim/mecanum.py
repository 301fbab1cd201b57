"""Mecanum-wheel kinematics of the youBot base (thesis 4.2.1).

Four mecanum wheels, rollers at 45 deg, in the usual "X" (AB) arrangement
seen from above. Wheel order is FL, FR, RL, RR (front-left, front-right,
rear-left, rear-right); wheel angular speeds in rad/s, positive rolls the
robot forward. With ``k = lx + ly`` (half wheelbase + half track, metres)
and ``R`` the wheel radius::

    w_FL = (vx - vy - k wz) / R        w_FR = (vx + vy + k wz) / R
    w_RL = (vx + vy - k wz) / R        w_RR = (vx - vy + k wz) / R

which is the thesis' set v1..v4 with its wheels renumbered FL, RL, FR, RR
and the sign of ``wz`` taken counter-clockwise positive (z up). The forward
kinematics is the least-squares inverse of that 4x3 matrix.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..world import BodyTwist, Pose2D, wrap_angle


@dataclass(frozen=True)
class MecanumGeometry:
    """Wheel radius and wheel positions, metres."""

    wheel_radius_m: float = 0.0475
    half_wheelbase_m: float = 0.2355
    half_track_m: float = 0.150

    @property
    def k_m(self) -> float:
        return self.half_wheelbase_m + self.half_track_m

    def inverse_matrix(self) -> np.ndarray:
        """4x3 matrix J with ``wheel_rad_s = J @ (vx, vy, wz)``."""
        k, r = self.k_m, self.wheel_radius_m
        return np.array([[1.0, -1.0, -k], [1.0, 1.0, k], [1.0, 1.0, -k], [1.0, -1.0, k]]) / r

    def forward_matrix(self) -> np.ndarray:
        """3x4 matrix with ``(vx, vy, wz) = F @ wheel_rad_s`` (F J = I)."""
        k, r = self.k_m, self.wheel_radius_m
        return (r / 4.0) * np.array(
            [[1.0, 1.0, 1.0, 1.0], [-1.0, 1.0, 1.0, -1.0], [-1.0 / k, 1.0 / k, -1.0 / k, 1.0 / k]]
        )


@functools.lru_cache(maxsize=8)
def _matrices(geometry: MecanumGeometry) -> tuple[np.ndarray, np.ndarray]:
    """``(inverse, forward)`` matrices of ``geometry``, made once (read-only):
    the conversions below run on every command and every step."""
    J, F = geometry.inverse_matrix(), geometry.forward_matrix()
    J.flags.writeable = F.flags.writeable = False
    return J, F


def wheel_speeds_from_twist(twist: BodyTwist, geometry: MecanumGeometry = MecanumGeometry()) -> np.ndarray:
    """Inverse kinematics: body twist (m/s, rad/s) -> wheel speeds FL, FR, RL, RR (rad/s)."""
    return _matrices(geometry)[0] @ np.array([twist.vx, twist.vy, twist.wz])


def twist_from_wheel_speeds(wheel_rad_s: np.ndarray, geometry: MecanumGeometry = MecanumGeometry()) -> BodyTwist:
    """Forward kinematics: wheel speeds (rad/s) -> body twist in the base frame."""
    vx, vy, wz = _matrices(geometry)[1] @ np.asarray(wheel_rad_s, dtype=float)
    return BodyTwist(float(vx), float(vy), float(wz))


def integrate_pose(pose: Pose2D, dx_m: float, dy_m: float, dyaw_rad: float) -> Pose2D:
    """Apply a body-frame displacement over one step to a planar pose.

    Uses the midpoint heading, exact enough at control rates (error O(dyaw^2)).
    """
    mid = pose.yaw + 0.5 * dyaw_rad
    c, s = math.cos(mid), math.sin(mid)
    return Pose2D(pose.x + c * dx_m - s * dy_m, pose.y + s * dx_m + c * dy_m, wrap_angle(pose.yaw + dyaw_rad))


def wheel_angles_after(angles_rad: np.ndarray, turn_rad: np.ndarray, substeps: int) -> np.ndarray:
    """The four wheels' angles (rad) after ``substeps`` physics substeps of
    ``turn_rad`` each: added substep by substep, so they round as the
    substeps' in-place ``angles += turn`` did, in Python floats (a third of
    ten numpy adds on four numbers) and out of the physics loop."""
    a0, a1, a2, a3 = angles_rad.tolist()
    t0, t1, t2, t3 = turn_rad.tolist()
    for _ in range(substeps):
        a0 += t0
        a1 += t1
        a2 += t2
        a3 += t3
    return np.array([a0, a1, a2, a3])
