"""The parcel as the wrist camera sees it: where its centre is, given the
pose of the ArUco marker printed on one of its faces. Shared by
align_with_aruco (which aligns the base to it) and place (which verifies the
put-down with it)."""

from __future__ import annotations

import math

import numpy as np
from reparto.framework.world import Pose2D

from .arm_motion import yaw_of

__all__ = ["parcel_from_marker"]


def parcel_from_marker(T_base_marker: np.ndarray, parcel_size_m: float) -> np.ndarray:
    """``T_base_parcel`` (level) from the pose of a marker printed on one of
    the parcel's faces: the centre lies half a parcel behind the marker,
    against its outward normal (marker ``z``). The yaw is the marker's ``x``
    axis for a top-face marker, the face normal's heading for a side face
    (the parcel is square: either is its yaw modulo a quarter turn)."""
    normal = T_base_marker[:3, 2]
    centre = T_base_marker[:3, 3] - normal * (parcel_size_m / 2.0)
    if abs(normal[2]) >= math.cos(math.radians(45.0)):
        yaw = yaw_of(T_base_marker)
    else:
        yaw = math.atan2(normal[1], normal[0])
    T = Pose2D(0.0, 0.0, yaw).matrix()
    T[:3, 3] = centre
    return T
