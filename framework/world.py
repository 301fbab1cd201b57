"""The World interface: everything a skill may know about and do to the robot.

A skill receives exactly one :class:`World`. It can command the base, the
arm and the gripper, and read the robot's own sensors (wheel odometry, the
laser scan, the wrist camera, joint states, the clock) plus the prior
knowledge a real robot would be given (the occupancy map and the named places
of its site). It can *not* read where the robot or the objects really are:
that is :class:`GroundTruth`, a separate interface that only the runner, the
logger, the benchmarks and the tests receive.

A simulated backend (``reparto.framework.sim``) implements both; a real
youBot backend would implement :class:`World` alone.

Conventions: SI units (metres, radians, seconds), right-handed frames, ``z``
up. ``T_a_b`` is the 4x4 homogeneous transform of frame ``b`` expressed in
frame ``a`` (so ``p_a = T_a_b @ p_b``). Planar poses are ``(x_m, y_m,
yaw_rad)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: position in metres, heading in radians."""

    x: float
    y: float
    yaw: float

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.yaw], dtype=float)

    def matrix(self, z_m: float = 0.0) -> np.ndarray:
        """The pose as a 4x4 homogeneous transform (z up, at height ``z_m``)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = [self.x, self.y, z_m]
        return T

    def compose(self, other: Pose2D) -> Pose2D:
        """``self (+) other``: ``other`` expressed in ``self``'s frame, mapped out."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.yaw + other.yaw),
        )

    def inverse(self) -> Pose2D:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.yaw))


def wrap_angle(a: float) -> float:
    """Wrap an angle in radians to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class BodyTwist:
    """Base velocity in the base frame: ``vx, vy`` in m/s, ``wz`` in rad/s."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0


@dataclass(frozen=True)
class Odometry:
    """Wheel odometry: the base pose integrated from wheel encoders in the
    ``odom`` frame (starts at the origin, drifts with wheel slip), and the
    body twist measured over the last step."""

    stamp_s: float
    pose: Pose2D
    twist: BodyTwist


@dataclass(frozen=True)
class LaserScan:
    """One planar laser scan, as ROS' sensor_msgs/LaserScan.

    ``ranges_m[i]`` is the range of the beam at
    ``angle_min_rad + i * angle_increment_rad`` in the laser frame; a beam
    with no return within ``range_max_m`` reads ``math.inf`` (REP 117).
    ``T_base_laser`` is the laser's planar pose in the base frame.
    """

    stamp_s: float
    angle_min_rad: float
    angle_increment_rad: float
    range_min_m: float
    range_max_m: float
    ranges_m: np.ndarray
    T_base_laser: Pose2D

    @property
    def angles_rad(self) -> np.ndarray:
        return self.angle_min_rad + self.angle_increment_rad * np.arange(len(self.ranges_m))


@dataclass(frozen=True)
class CameraFrame:
    """One wrist-camera image.

    ``rgb`` is HxWx3 uint8; ``K`` the 3x3 pinhole intrinsics (OpenCV
    convention: x right, y down, z forward, no distortion);
    ``T_armbase_camera`` the camera's optical frame in the arm base frame at
    capture time (from the arm's joint encoders).
    """

    stamp_s: float
    rgb: np.ndarray
    K: np.ndarray
    T_armbase_camera: np.ndarray


@dataclass(frozen=True)
class JointStates:
    """Arm and gripper joints: names, positions (rad or m), velocities."""

    stamp_s: float
    names: tuple[str, ...]
    positions: np.ndarray
    velocities: np.ndarray
    gripper_width_m: float


@dataclass(frozen=True)
class TableInfo:
    """A table the robot serves: where to stand and where to put things."""

    name: str
    approach: Pose2D
    top_height_m: float
    place_center_xy_m: tuple[float, float]
    place_size_xy_m: tuple[float, float]


@dataclass
class OccupancyMap:
    """A ROS map_server style occupancy grid.

    ``occupied[r, c]`` is True where the cell is an obstacle; row 0 is the
    *bottom* of the map (world y grows with the row index, unlike the PNG).
    ``origin`` is the world pose of cell (0, 0)'s lower-left corner.
    """

    occupied: np.ndarray
    resolution_m: float
    origin: Pose2D
    unknown: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float):
        """World metres -> (row, col) integer indices (may be out of bounds)."""
        col = np.floor((np.asarray(x) - self.origin.x) / self.resolution_m).astype(int)
        row = np.floor((np.asarray(y) - self.origin.y) / self.resolution_m).astype(int)
        return row, col

    def cell_to_world(self, row, col):
        """(row, col) -> world metres of the cell centre."""
        x = self.origin.x + (np.asarray(col) + 0.5) * self.resolution_m
        y = self.origin.y + (np.asarray(row) + 0.5) * self.resolution_m
        return x, y


@dataclass(frozen=True)
class SiteInfo:
    """Prior knowledge of the site a robot is given with its mission: the
    map, named poses (``home``, approach poses), tables, and the printed
    size of the fiducial markers. None of it is live ground truth."""

    map: OccupancyMap
    locations: dict[str, Pose2D]
    tables: dict[str, TableInfo]
    marker_length_m: float
    parcel_size_m: float = 0.05
    extras: dict = field(default_factory=dict)


@dataclass(frozen=True)
class RobotInfo:
    """Fixed facts of the robot a skill may rely on (its datasheet and
    calibration, not live state).

    ``T_base_armbase``: the arm's base frame (DH frame 0) in the base frame;
    ``T_base_platform``: the centre of the rear carrying platform's top
    surface in the base frame; joint limits in radians, gripper width in
    metres; base speed limits in m/s and rad/s.
    """

    T_base_armbase: np.ndarray
    T_base_platform: np.ndarray
    arm_joint_names: tuple[str, ...]
    arm_lower_rad: np.ndarray
    arm_upper_rad: np.ndarray
    gripper_max_width_m: float
    footprint_xy_m: tuple[float, float]
    max_speed_m_s: float = 0.8
    max_yaw_rate_rad_s: float = 1.5
    extras: dict = field(default_factory=dict)


@runtime_checkable
class World(Protocol):
    """What a skill may do and sense. All methods are cheap unless noted."""

    # --- time and prior knowledge
    def time_s(self) -> float:
        """Simulated (or wall, on a real robot) time since mission start, s."""

    def site(self) -> SiteInfo:
        """The map and named places of the site."""

    def robot(self) -> RobotInfo:
        """The robot's fixed geometry and limits."""

    # --- base
    def set_wheel_speeds(self, wheel_rad_s: np.ndarray) -> None:
        """Command the four wheel angular speeds (rad/s), order FL, FR, RL, RR."""

    def set_base_twist(self, twist: BodyTwist) -> None:
        """Command a body twist; goes through the mecanum inverse kinematics."""

    def odometry(self) -> Odometry:
        """Latest wheel odometry."""

    def laser_scan(self) -> LaserScan:
        """Latest laser scan (refreshed at the laser's rate)."""

    # --- arm, gripper, camera
    def set_arm_targets(self, q_rad: np.ndarray) -> None:
        """Position targets for the five arm joints (rad), clipped to limits."""

    def set_gripper_width(self, width_m: float) -> None:
        """Target opening between the fingers, metres (0 closes)."""

    def joint_states(self) -> JointStates:
        """Arm and gripper joint positions and velocities."""

    def capture_frame(self) -> CameraFrame:
        """Render and return one wrist-camera frame (costly: tens of ms)."""


@runtime_checkable
class GroundTruth(Protocol):
    """Evaluation-only truth; never handed to a skill."""

    def robot_pose(self) -> Pose2D:
        """True base pose in the world frame."""

    def object_poses(self) -> dict[str, np.ndarray]:
        """True 4x4 world poses of movable objects, keyed ``parcel_<id>``."""

    def in_collision(self) -> bool:
        """Whether the robot base touches anything but the floor now."""


class WorldBackend(Protocol):
    """What the runner drives: the skill-facing :class:`World`, the
    :class:`GroundTruth`, and the clock."""

    world: World
    truth: GroundTruth | None

    def step(self, dt_s: float) -> None:
        """Advance the world by ``dt_s`` seconds."""

    def close(self) -> None:
        """Release the simulator or the robot connection."""
