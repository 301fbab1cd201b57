"""align_with_aruco, pick and place against a small kinematic fake World.

The fake moves the base exactly as commanded, drives the arm joints
towards their targets at a bounded speed, renders the parcel's marker with
OpenCV (projectPoints + warpPerspective) into the wrist camera, and holds
the parcel while the fingers are closed on it (a closing gripper stops at
the parcel's width when the parcel is between the pads). It checks the
skills' state machines and geometry without SAPIEN; the physics is tested
in tests/sim/.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest
from py_trees.common import Status
from reparto.framework.sim.youbot import robot_info
from reparto.framework.testing import make_skill
from reparto.framework.world import (
    BodyTwist,
    CameraFrame,
    JointStates,
    OccupancyMap,
    Odometry,
    Pose2D,
    RobotInfo,
    SiteInfo,
    TableInfo,
)
from reparto.skills.align_with_aruco import AlignWithAruco, base_step_to
from reparto.skills.lib import arm_kinematics as ak
from reparto.skills.lib.arm_motion import platform_slot_base
from reparto.skills.lib.fiducials import render_marker_image
from reparto.skills.lib.parcel import parcel_from_marker
from reparto.skills.pick import Pick
from reparto.skills.place import Place, choose_drop_point, drop_point_in_region

MODEL = ak.arm_model_from_robot_info(robot_info())
PARCEL = 0.04
MARKER = 0.03
TABLE_TOP = 0.20
K = np.array([[433.0, 0, 320], [0, 433.0, 240], [0, 0, 1]])
T_LINK5_CAM = np.eye(4)
T_LINK5_CAM[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
T_LINK5_CAM[:3, 3] = [0.045, 0.0, 0.16]  # from the wrist (DH frame 4 turned by q5)


def _translation(xyz):
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


class FakeWorld:
    """A kinematic youBot: exact base motion and odometry, first-order arm."""

    def __init__(self, base: Pose2D, parcel_xy_yaw, tables: dict[str, TableInfo], rng):
        self.t = 0.0
        self.base = base
        self.odom0 = base
        self.twist = BodyTwist()
        self.q = np.array([0.0, -0.35, 2.2, 1.1, 0.0])
        self.q_target = self.q.copy()
        self.width, self.width_target = 0.02, 0.02
        self.tables = tables
        self.held: np.ndarray | None = None  # T_tool_parcel while grasped
        self.after_drop = None  # a test's hook: world -> None, when the parcel has come to rest
        x, y, yaw = parcel_xy_yaw
        self.T_world_parcel = Pose2D(x, y, yaw).matrix(TABLE_TOP + PARCEL / 2)
        self.rng = rng
        self.info = RobotInfo(
            T_base_armbase=_translation((0.12, 0.0, 0.145)),
            T_base_platform=_translation((-0.08, 0.0, 0.155)),
            arm_joint_names=tuple(f"arm_joint_{i}" for i in range(1, 6)),
            arm_lower_rad=MODEL.lower_rad,
            arm_upper_rad=MODEL.upper_rad,
            gripper_max_width_m=0.07,
            footprint_xy_m=(0.58, 0.38),
            extras={
                "dh_theta_offset_d_a_alpha": [[r.theta_offset_rad, r.d_m, r.a_m, r.alpha_rad] for r in MODEL.dh],
                **{
                    k: robot_info().extras[k]
                    for k in (
                        "camera_look_pose_rad",
                        "camera_search_poses_rad",
                        "stow_pose_rad",
                        "carry_point_m",
                        "max_grasp_tilt_rad",
                    )
                },
            },
        )
        grid = OccupancyMap(np.zeros((10, 10), bool), 0.1, Pose2D(0, 0, 0))
        self._site = SiteInfo(grid, {}, tables, MARKER, PARCEL)

    # --- World
    def time_s(self):
        return self.t

    def site(self):
        return self._site

    def robot(self):
        return self.info

    def set_base_twist(self, twist):
        self.twist = twist

    def set_wheel_speeds(self, wheel_rad_s):
        raise NotImplementedError

    def odometry(self):
        return Odometry(self.t, self.odom0.inverse().compose(self.base), self.twist)

    def laser_scan(self):
        raise NotImplementedError

    def set_arm_targets(self, q_rad):
        self.q_target = np.clip(np.asarray(q_rad, float), MODEL.lower_rad, MODEL.upper_rad)

    def set_gripper_width(self, width_m):
        self.width_target = float(np.clip(width_m, 0.0, 0.07))

    def joint_states(self):
        return JointStates(self.t, self.info.arm_joint_names, self.q.copy(), np.zeros(5), self.width)

    def _T_world_armbase(self):
        return self.base.matrix() @ self.info.T_base_armbase

    def _T_world_tool(self):
        return self._T_world_armbase() @ ak.forward_kinematics(self.q, MODEL)

    def capture_frame(self):
        T_A_link5 = ak.link_frames(self.q, MODEL)[4] @ _translation((0, 0, -MODEL.wrist_to_tool_m))
        T_A_cam = T_A_link5 @ T_LINK5_CAM
        T_cam_marker = (
            np.linalg.inv(self._T_world_armbase() @ T_A_cam) @ self.T_world_parcel @ _translation((0, 0, PARCEL / 2))
        )
        if T_cam_marker[2, 3] > 0.03 and T_cam_marker[2, 2] < -0.2:
            rgb = render_marker_image(7, MARKER, T_cam_marker, K)
        else:
            rgb = np.full((480, 640, 3), 200, np.uint8)
        noise = self.rng.normal(0.0, 2.0, rgb.shape)
        rgb = np.clip(rgb + noise, 0, 255).astype(np.uint8)
        return CameraFrame(self.t, rgb, K, T_A_cam)

    # --- simulation
    def step(self, dt):
        self.t += dt
        self.base = self.base.compose(Pose2D(self.twist.vx * dt, self.twist.vy * dt, self.twist.wz * dt))
        self.q += np.clip(self.q_target - self.q, -3.0 * dt, 3.0 * dt)
        T_tool = self._T_world_tool()
        if self.held is None and self.width_target < self.width:
            # Closing: does the parcel sit between the pads?
            rel = np.linalg.inv(T_tool) @ self.T_world_parcel
            if np.all(np.abs(rel[:3, 3]) < [0.012, 0.012, 0.02]) and self.width - 0.1 * dt <= PARCEL:
                self.width = PARCEL
                self.held = rel
                return
        if self.held is not None:
            if self.width_target > PARCEL + 0.002:
                self.held = None
                self._drop()
            else:
                self.T_world_parcel = T_tool @ self.held
                return
        self.width += float(np.clip(self.width_target - self.width, -0.1 * dt, 0.1 * dt))

    def drive_to(self, pose: Pose2D):
        """Drive (kinematically) to ``pose``, carrying what lies on the platform."""
        T_rel = np.linalg.inv(self.base.matrix()) @ self.T_world_parcel
        on_platform = np.linalg.norm(T_rel[:2, 3] - self.info.T_base_platform[:2, 3]) < 0.2
        self.base = pose
        if on_platform:
            self.T_world_parcel = pose.matrix() @ T_rel

    def _drop(self):
        """Let go: the parcel falls level onto whatever is under it."""
        x, y = self.T_world_parcel[:2, 3]
        yaw = math.atan2(self.T_world_parcel[1, 0], self.T_world_parcel[0, 0])
        z = PARCEL / 2
        for t in self.tables.values():
            if np.all(np.abs(np.array([x, y]) - t.place_center_xy_m) <= np.array(t.place_size_xy_m) / 2 + 0.05):
                z = t.top_height_m + PARCEL / 2
        plat = self.base.matrix() @ self.info.T_base_platform
        if np.linalg.norm(np.array([x, y]) - plat[:2, 3]) < 0.2:
            z = plat[2, 3] + PARCEL / 2
        self.T_world_parcel = Pose2D(x, y, yaw).matrix(z)
        if self.after_drop is not None:
            self.after_drop(self)


# As scenes/office.yaml lays them out: the robot parks 0.32 m from the
# table edge, the place region is 0.06 m in from the edge.
TABLES = {
    "table_A": TableInfo("table_A", Pose2D(1.2, 1.57, -math.pi / 2), TABLE_TOP, (1.2, 1.19), (0.16, 0.08)),
    "table_C": TableInfo("table_C", Pose2D(1.12, 6.2, math.pi), TABLE_TOP, (0.74, 6.2), (0.08, 0.16)),
}


def _approach_parcel_xy():
    """Parcel 7 in the middle of table_A's place region."""
    return TABLES["table_A"].place_center_xy_m


def _run(skill, world, max_ticks=3000, bb=None):
    for _ in range(max_ticks):
        if bb is not None:
            bb()
        skill.tick_once()
        if skill.status != Status.RUNNING:
            return skill.status
        world.step(0.05)
    return skill.status


pytestmark = pytest.mark.usefixtures("clean_blackboard")


def _world(seed, dx=0.0, dy=0.0, dyaw=0.0, parcel_yaw=0.1):
    px, py = _approach_parcel_xy()
    start = TABLES["table_A"].approach.compose(Pose2D(dx, dy, dyaw))
    return FakeWorld(start, (px, py, parcel_yaw), TABLES, np.random.default_rng(seed))


def test_base_step_brings_the_parcel_to_the_goal():
    parcel, goal = Pose2D(0.4, 0.1, 0.2), Pose2D(0.3, 0.0, 0.0)
    step = base_step_to(parcel, goal)
    # After moving by `step`, the parcel seen from the new base is the goal.
    seen = step.inverse().compose(parcel)
    assert np.allclose(seen.as_array(), goal.as_array(), atol=1e-12)


@pytest.mark.parametrize("face", ["top", "+x", "-y"])
def test_parcel_centre_from_a_marker_on_any_face(face):
    T_base_parcel = Pose2D(0.4, -0.05, 0.3).matrix(0.1)
    R = {
        "top": np.eye(3),  # marker frame: z = outward normal, x along the printed marker's right
        "+x": np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]]),
        "-y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    }[face]
    T_parcel_marker = np.eye(4)
    T_parcel_marker[:3, :3] = R
    T_parcel_marker[:3, 3] = R[:, 2] * PARCEL / 2
    est = parcel_from_marker(T_base_parcel @ T_parcel_marker, PARCEL)
    np.testing.assert_allclose(est[:3, 3], T_base_parcel[:3, 3], atol=1e-12)
    yaw = math.atan2(est[1, 0], est[0, 0])
    assert abs(math.remainder(yaw - 0.3, math.pi / 2)) < 1e-9
    np.testing.assert_allclose(est[:3, 2], [0, 0, 1], atol=1e-12)


def test_drop_point_is_clamped_into_the_region():
    p = drop_point_in_region((0.0, 0.0), (0.4, 0.2), 0.05, (1.0, -1.0))
    assert np.allclose(p, [0.15, -0.05])
    assert np.allclose(drop_point_in_region((0, 0), (0.4, 0.2), 0.0, (0.1, 0.05)), [0.1, 0.05])


def test_drop_point_is_the_centre_when_the_arm_reaches_it():
    assert np.allclose(choose_drop_point((0.0, 0.0), (0.4, 0.2), 0.05, (0.03, 0.02), 0.06), [0.0, 0.0])
    # centre too far from the reach: the nearest region point instead
    assert np.allclose(choose_drop_point((0.0, 0.0), (0.4, 0.2), 0.05, (0.3, 0.0), 0.06), [0.15, 0.0])


def test_platform_slot_is_on_the_platform_and_reachable():
    w = _world(0)
    slot = platform_slot_base(w.info, MODEL)
    assert abs(slot[1]) < 0.17 and abs(slot[0] - w.info.T_base_platform[0, 3]) < 1e-9


@pytest.mark.parametrize("dx,dy,dyaw", [(0.0, 0.0, 0.0), (-0.1, 0.08, 0.12), (0.05, -0.12, -0.15)])
def test_align_reaches_tolerance_from_offsets(dx, dy, dyaw):
    world = _world(1, dx, dy, dyaw)
    skill = make_skill(AlignWithAruco, world, marker_id=7)
    assert _run(skill, world) == Status.SUCCESS, skill.feedback_message
    T_base_parcel = np.linalg.inv(world.base.matrix()) @ world.T_world_parcel
    # Graded against the fake's truth: within the skill's tolerances (+ estimate error).
    assert abs(T_base_parcel[1, 3]) < 0.015
    assert abs(T_base_parcel[0, 3] - 0.34) < 0.02
    yaw = math.atan2(T_base_parcel[1, 0], T_base_parcel[0, 0])
    assert abs(math.remainder(yaw, math.pi / 2)) < math.radians(3)


def test_align_reports_marker_not_found():
    world = _world(2)
    world.T_world_parcel[:3, 3] += [5.0, 0.0, 0.0]  # nowhere near the robot
    skill = make_skill(AlignWithAruco, world, marker_id=7)
    assert _run(skill, world) == Status.FAILURE
    assert skill.failure_reason == "marker_not_found"


def test_pick_without_alignment_fails_cleanly():
    world = _world(3)
    skill = make_skill(Pick, world, marker_id=7)
    assert _run(skill, world) == Status.FAILURE
    assert skill.failure_reason == "no_parcel_pose"


def test_pick_reports_a_missed_grasp():
    world = _world(4)
    align = make_skill(AlignWithAruco, world, marker_id=7)
    assert _run(align, world) == Status.SUCCESS
    world.T_world_parcel[:3, 3] += [0.0, 0.0, -1.0]  # someone took it: nothing between the fingers
    pick = make_skill(Pick, world, marker_id=7)
    assert _run(pick, world) == Status.FAILURE
    assert pick.failure_reason == "grasp_failed"


def test_align_pick_place_moves_the_parcel():
    world = _world(5, 0.06, -0.05, 0.08)
    align = make_skill(AlignWithAruco, world, marker_id=7)
    assert _run(align, world) == Status.SUCCESS, align.feedback_message
    pick = make_skill(Pick, world, marker_id=7)
    assert _run(pick, world) == Status.SUCCESS, pick.feedback_message
    plat = world.base.matrix() @ world.info.T_base_platform
    assert np.linalg.norm(world.T_world_parcel[:2, 3] - plat[:2, 3]) < 0.13
    assert abs(world.T_world_parcel[2, 3] - (plat[2, 3] + PARCEL / 2)) < 1e-9
    assert world.held is None
    # Drive to table_C (the fake base is kinematic; odometry follows it).
    world.drive_to(TABLES["table_C"].approach)
    bb = py_trees.blackboard.Client(name="localizer")
    bb.register_key("robot_pose_est", access=py_trees.common.Access.WRITE)
    place = make_skill(Place, world, target="table_C")
    status = _run(place, world, bb=lambda: bb.set("robot_pose_est", world.base))
    assert status == Status.SUCCESS, place.feedback_message
    t = TABLES["table_C"]
    assert np.all(np.abs(world.T_world_parcel[:2, 3] - t.place_center_xy_m) <= np.array(t.place_size_xy_m) / 2)
    assert abs(world.T_world_parcel[2, 3] - (TABLE_TOP + PARCEL / 2)) < 1e-9
    assert place.bb_get("carrying") is None


def _carrying_to_table_c(seed):
    """A world where pick has put parcel 7 on the platform and the base
    stands at table_C's approach pose; and the pose feed place reads."""
    world = _world(seed, 0.03, 0.02, -0.04)
    assert _run(make_skill(AlignWithAruco, world, marker_id=7), world) == Status.SUCCESS
    assert _run(make_skill(Pick, world, marker_id=7), world) == Status.SUCCESS
    world.drive_to(TABLES["table_C"].approach)
    bb = py_trees.blackboard.Client(name="localizer")
    bb.register_key("robot_pose_est", access=py_trees.common.Access.WRITE)
    return world, lambda: bb.set("robot_pose_est", world.base)


def test_place_reports_not_verified_when_the_marker_is_not_seen_after_placing():
    world, feed = _carrying_to_table_c(6)
    world.after_drop = lambda w: w.T_world_parcel.__setitem__((slice(0, 3), 3), [9.0, 9.0, 0.02])  # knocked away
    place = make_skill(Place, world, target="table_C")
    assert _run(place, world, bb=feed) == Status.FAILURE
    assert place.failure_reason == "not_verified" and "not seen" in place.feedback_message


def _shift_after_drop(dx_m):
    def shift(w):
        w.T_world_parcel[0, 3] += dx_m

    return shift


@pytest.mark.parametrize("tol_m,status", [(0.03, Status.FAILURE), (0.09, Status.SUCCESS)])
def test_place_verify_tolerance_decides(tol_m, status):
    """The parcel slides 6 cm after release (still in view): outside a 3 cm
    tolerance that is not_verified, inside a 9 cm one it is placed."""
    world, feed = _carrying_to_table_c(7)
    world.after_drop = _shift_after_drop(-0.06)
    place = make_skill(Place, world, target="table_C", verify_tol_m=tol_m)
    assert _run(place, world, bb=feed) == status, place.feedback_message
    if status == Status.FAILURE:
        assert place.failure_reason == "not_verified" and "from the drop point" in place.feedback_message
        seen_cm = float(place.feedback_message.split("marker seen ")[1].split(" cm")[0])
        assert 4.5 < seen_cm < 7.5  # the measured error is the slide, not noise


def test_place_without_verify_does_not_look():
    world, feed = _carrying_to_table_c(8)
    world.after_drop = lambda w: w.T_world_parcel.__setitem__((slice(0, 3), 3), [9.0, 9.0, 0.02])
    place = make_skill(Place, world, target="table_C", verify=False)
    assert _run(place, world, bb=feed) == Status.SUCCESS, place.feedback_message
