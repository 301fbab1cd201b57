"""align_with_aruco: re-position the base with the wrist camera until the
parcel is graspable (the thesis' capture + recolocacion).

Each cycle: hold the arm in a look pose, take a frame, find the parcel's
ArUco marker (DICT_4X4_50), solve its pose with the marker's printed size,
and chain ``T_base_marker = T_base_armbase @ T_armbase_camera @
T_camera_marker`` (the thesis' pos_aruco_t). The parcel centre is half a
parcel below the marker (it is printed on the top face). If it is not yet
within tolerance of the grasp spot in front of the arm, the base makes one
step, closed on wheel odometry, that would bring it there; then it stops,
settles and looks again. A marker out of view starts a bounded sweep of the
first arm joint. The base pose estimate (``robot_pose_est``) is only used to
publish the parcel in the world frame; alignment itself is relative.
"""

from __future__ import annotations

import math

import numpy as np
from reparto.framework.skill import Param, Port, Status
from reparto.framework.world import BodyTwist, Pose2D

from .lib.arm_motion import ScriptedSkill, look_pose_rad, search_poses_rad, square_yaw, yaw_of
from .lib.fiducials import MarkerDetector
from .lib.parcel import parcel_from_marker

__all__ = ["AlignWithAruco", "search_views", "base_step_to"]


def search_views(look_q_rad, other_looks_rad=()) -> list[np.ndarray]:
    """The bounded search: the look pose, then the robot's other looks
    (``other_looks_rad``, the youBot's: nearer and farther, from its
    description), then each of them swept sideways with the first joint
    (+-0.45, +-0.9 rad)."""
    views = []
    for dq1 in (0.0, 0.45, -0.45, 0.9, -0.9):
        for base in (look_q_rad, *other_looks_rad):
            q = np.array(base, float)
            q[0] += dq1
            views.append(q)
    return views


def base_step_to(parcel_in_base: Pose2D, goal_in_base: Pose2D) -> Pose2D:
    """The base motion (in the current base frame) after which the parcel
    sits at ``goal_in_base``: ``D = P (+) G^-1``."""
    return parcel_in_base.compose(goal_in_base.inverse())


class AlignWithAruco(ScriptedSkill):
    """Move the base until the parcel's marker is in the grasp spot."""

    name = "align_with_aruco"
    params = {
        "marker_id": Param(int, doc="ArUco id (DICT_4X4_50) of the parcel", min=0, max=49, refers="marker"),
        "reach_m": Param(
            float, 0.22, "wanted distance of the parcel centre ahead of the arm base", min=0.1, max=0.3, unit="m"
        ),
        "lateral_tol_m": Param(float, 0.01, "allowed sideways error", min=0.001, max=0.1, unit="m"),
        "range_tol_m": Param(float, 0.015, "allowed error along the robot's heading", min=0.001, max=0.1, unit="m"),
        "yaw_tol_deg": Param(float, 2.0, "allowed parcel yaw (modulo 90 deg)", min=0.1, max=45.0, unit="deg"),
        "max_steps": Param(int, 12, "base steps before giving up with not_aligned", min=1, max=100),
        "max_step_m": Param(float, 0.25, "longest single base step", min=0.01, max=1.0, unit="m"),
        "speed_m_s": Param(float, 0.12, "base speed during a step", min=0.01, max=0.5, unit="m/s"),
        "yaw_rate_rad_s": Param(float, 0.35, "base turn rate during a step", min=0.01, max=1.5, unit="rad/s"),
        "settle_s": Param(float, 0.3, "wait after stopping before a capture", min=0.0, max=3.0, unit="s"),
        "look_q_rad": Param(
            list,
            None,
            "arm look pose (5 joint values); default: the robot's (its description's look pose)",
            unit="rad",
            items=Param(float),
            length=5,
        ),
        "time_limit_s": Param(float, 90.0, "give up after this long", min=1.0, unit="s"),
    }
    reads = {"robot_pose_est": Port(Pose2D, "base pose estimate in the world", optional=True)}
    writes = {
        "parcel_pose_base": Port(np.ndarray, "T_base_parcel (4x4, metres) at the last capture"),
        "parcel_pose_est": Port((np.ndarray, type(None)), "T_world_parcel from robot_pose_est, None without it"),
    }
    failures = {
        "marker_not_found": "the marker is in none of the look poses' views",
        "not_aligned": "not graspable after `max_steps` base steps",
        "timeout": "over `time_limit_s`",
    }

    def setup_skill(self) -> None:
        self.detector = MarkerDetector()

    def script(self):
        world = self.world
        robot, site, _model, motion = self.begin_arm_work()
        T_bA = robot.T_base_armbase
        goal = Pose2D(float(T_bA[0, 3] + self.p.reach_m), float(T_bA[1, 3]), 0.0)
        yaw_tol = math.radians(self.p.yaw_tol_deg)
        views = search_views(
            self.p.look_q_rad if self.p.look_q_rad is not None else look_pose_rad(robot), search_poses_rad(robot)
        )
        steps, search = 0, 0
        while True:
            yield from motion.move(views[search])
            yield from self.wait_s(self.p.settle_s)
            frame = world.capture_frame()
            det = self.detector.find(frame.rgb, self.p.marker_id, frame.K, site.marker_length_m)
            if det is None or det.T_camera_marker is None:
                search += 1
                if search >= len(views):
                    return self.fail("marker_not_found", f"marker {self.p.marker_id} not seen in {len(views)} views")
                continue
            search = 0
            T_base_parcel = parcel_from_marker(T_bA @ frame.T_armbase_camera @ det.T_camera_marker, site.parcel_size_m)
            self._publish(T_base_parcel)
            parcel = Pose2D(float(T_base_parcel[0, 3]), float(T_base_parcel[1, 3]), square_yaw(yaw_of(T_base_parcel)))
            ex, ey, eyaw = parcel.x - goal.x, parcel.y - goal.y, parcel.yaw
            self.feedback_message = (
                f"error x {ex * 100:+.1f} cm, y {ey * 100:+.1f} cm, yaw {math.degrees(eyaw):+.1f} deg"
            )
            if abs(ey) <= self.p.lateral_tol_m and abs(ex) <= self.p.range_tol_m and abs(eyaw) <= yaw_tol:
                return Status.SUCCESS
            steps += 1
            if steps > self.p.max_steps:
                return self.fail("not_aligned", f"after {self.p.max_steps} steps: {self.feedback_message}")
            step = base_step_to(parcel, goal)
            n = math.hypot(step.x, step.y)
            if n > self.p.max_step_m:
                step = Pose2D(step.x * self.p.max_step_m / n, step.y * self.p.max_step_m / n, step.yaw)
            yield from self._drive(step)
            yield from self.wait_s(self.p.settle_s)

    def _drive(self, step: Pose2D):
        """Move the base by ``step`` (base frame), closed on odometry."""
        world = self.world
        target = world.odometry().pose.compose(step)
        t_end = (
            world.time_s() + 2.0 + math.hypot(step.x, step.y) / self.p.speed_m_s + abs(step.yaw) / self.p.yaw_rate_rad_s
        )
        while world.time_s() < t_end:
            e = world.odometry().pose.inverse().compose(target)
            if math.hypot(e.x, e.y) < 0.002 and abs(e.yaw) < math.radians(0.2):
                break
            k = 2.0
            vx, vy = k * e.x, k * e.y
            v = math.hypot(vx, vy)
            if v > self.p.speed_m_s:
                vx, vy = vx * self.p.speed_m_s / v, vy * self.p.speed_m_s / v
            wz = max(-self.p.yaw_rate_rad_s, min(self.p.yaw_rate_rad_s, k * e.yaw))
            world.set_base_twist(BodyTwist(vx, vy, wz))
            yield
        world.set_base_twist(BodyTwist())

    def _publish(self, T_base_parcel: np.ndarray) -> None:
        self.bb_set("parcel_pose_base", T_base_parcel)
        est = self.bb_get("robot_pose_est")
        self.bb_set("parcel_pose_est", None if est is None else est.matrix() @ T_base_parcel)
