"""The simulated KUKA youBot: its dimensions, arm geometry and limits.

The URDF generator (:mod:`.urdf`), the backend and
:class:`~reparto.framework.world.RobotInfo` read them here. The numbers a
scene or a skill also needs (footprint, front, laser, the arm's DH table,
the look pose) come from the robot description,
``scenes/robots/youbot/robot.yaml`` (:mod:`reparto.framework.robot`), so
each is written once; the rest are the simulator's own. Figures from the
thesis (seed notes 4.2) and the published youBot datasheet.

Frames: ``base`` is the base footprint (on the floor under the base centre,
x forward, z up). ``armbase`` is DH frame 0 of the arm, on the top of the
base, with z up and x forward. The arm's DH table is the thesis' Table 1
written for a z-up frame 0: ``a1 = +0.033`` and ``theta2 = q2 - pi/2`` (the
thesis' ``+pi/2`` with ``a1 = -0.033`` describes the same arm with frame 0
upside down). With it, ``q = 0`` is the arm straight up ("candle") with the
tool frame aligned to frame 0, and positive ``q2, q3, q4`` bend the arm
forward (towards +x). The tool frame (DH frame 5) is the grasp point between
the finger pads; its z axis is the approach direction, the fingers close
along its y axis.
"""

from __future__ import annotations

import math

import numpy as np

from ..robot import load_robot
from ..world import RobotInfo
from .mecanum import MecanumGeometry

DESCRIPTION = load_robot("youbot")
"""The robot description this module simulates."""

MECANUM = MecanumGeometry(wheel_radius_m=0.0475, half_wheelbase_m=0.2355, half_track_m=0.150)

FOOTPRINT_XY_M = DESCRIPTION.footprint_xy_m
CHASSIS_Z_M = (0.055, 0.145)
"""Bottom and top of the chassis box above the floor. The laser beam plane
runs below the bottom so the robot never sees itself."""

LASER_XYZ_M = DESCRIPTION.laser_xyz_m
"""Hokuyo URG-04LX under the front bumper, facing forward."""

ARMBASE_XYZ_M = (0.16, 0.0, CHASSIS_Z_M[1])
PLATFORM_CENTER_XY_M = (-0.04, 0.0)
PLATFORM_SIZE_XY_M = (0.22, 0.34)
PLATFORM_TOP_Z_M = CHASSIS_Z_M[1] + 0.01

ARM_JOINTS = ("arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5")
FINGER_JOINTS = ("gripper_finger_left", "gripper_finger_right")
WHEEL_JOINTS = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")
BASE_JOINTS = ("base_x", "base_y", "base_yaw")

DH = DESCRIPTION.arm_dh
"""DH table rows: (theta offset rad, d m, a m, alpha rad); theta_i = q_i + offset."""

ARM_LOWER_RAD = np.radians([-169.0, -65.0, -151.0, -102.5, -167.5])
ARM_UPPER_RAD = np.radians([169.0, 90.0, 146.0, 102.5, 167.5])

LOOK_POSE_RAD = DESCRIPTION.look_pose_rad
"""An arm pose whose wrist camera, from a table's approach pose, looks down
at the place region (what the skills look for a marker with)."""
SEARCH_POSES_RAD = DESCRIPTION.search_poses_rad
"""The nearer and farther looks a marker search adds to the look pose."""
STOW_POSE_RAD = DESCRIPTION.stow_pose_rad
"""The arm's travel posture, folded over the base."""

GRIPPER_MAX_WIDTH_M = 0.07
"""Widest opening between the finger pads (each finger travels 0..35 mm)."""
FINGER_PAD_Z_M = (0.198, 0.238)
"""Extent of the finger pads along the tool axis, measured from the wrist
(DH frame 4); the grasp point (tool frame) is at 0.218."""

CAMERA_IN_LINK5_XYZ_M = (0.045, 0.0, 0.16)
"""Wrist camera position in the last arm link's frame (beside the palm)."""
CAMERA_SIZE_PX = (640, 480)
CAMERA_FOVY_RAD = math.radians(58.0)

# Optical frame (x right, y down, z forward) in the link-5 frame: z along the
# approach axis z5, x along y5, y along -x5.
R_LINK5_OPTICAL = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
    )


def arm_fk(q_rad, upto: int = 5) -> np.ndarray:
    """T_armbase_frame<upto>: the DH product A1..A<upto> for joint angles ``q_rad``."""
    T = np.eye(4)
    for qi, (off, d, a, alpha) in zip(q_rad[:upto], DH[:upto]):
        T = T @ dh_transform(qi + off, d, a, alpha)
    return T


def translation(xyz) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def T_link5_camera() -> np.ndarray:
    """The camera's optical frame in the frame of arm link 5 (= DH frame 4 rotated by q5)."""
    T = translation(CAMERA_IN_LINK5_XYZ_M)
    T[:3, :3] = R_LINK5_OPTICAL
    return T


def T_armbase_camera(q_rad) -> np.ndarray:
    """Camera optical frame in the arm base frame, from the joint angles."""
    T4 = arm_fk(q_rad, upto=4)
    return T4 @ dh_rotation_z(q_rad[4] + DH[4][0]) @ T_link5_camera()


def dh_rotation_z(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def urdf_path():
    """The youBot's URDF, beside its description (generated by :mod:`.urdf`)."""
    return DESCRIPTION.urdf


def robot_info() -> RobotInfo:
    """The youBot's datasheet as a :class:`RobotInfo`."""
    T_platform = translation((*PLATFORM_CENTER_XY_M, PLATFORM_TOP_Z_M))
    return RobotInfo(
        T_base_armbase=translation(ARMBASE_XYZ_M),
        T_base_platform=T_platform,
        arm_joint_names=ARM_JOINTS,
        arm_lower_rad=ARM_LOWER_RAD.copy(),
        arm_upper_rad=ARM_UPPER_RAD.copy(),
        gripper_max_width_m=GRIPPER_MAX_WIDTH_M,
        footprint_xy_m=FOOTPRINT_XY_M,
        max_speed_m_s=0.8,
        max_yaw_rate_rad_s=1.5,
        extras={
            "dh_theta_offset_d_a_alpha": [list(row) for row in DH],
            "wheel_radius_m": MECANUM.wheel_radius_m,
            "half_wheelbase_m": MECANUM.half_wheelbase_m,
            "half_track_m": MECANUM.half_track_m,
            "wheel_order": ("FL", "FR", "RL", "RR"),
            "T_base_laser_xyz_m": LASER_XYZ_M,
            "platform_size_xy_m": PLATFORM_SIZE_XY_M,
            "finger_pad_length_m": FINGER_PAD_Z_M[1] - FINGER_PAD_Z_M[0],
            "camera_look_pose_rad": LOOK_POSE_RAD,
            "camera_search_poses_rad": SEARCH_POSES_RAD,
            "stow_pose_rad": STOW_POSE_RAD,
            "carry_point_m": DESCRIPTION.carry_point_m,
            "max_grasp_tilt_rad": DESCRIPTION.max_grasp_tilt_rad,
        },
    )
