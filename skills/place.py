"""place: take the parcel from the rear platform and put it down in the
target table's place region, then check with the wrist camera that it is
there.

Where the parcel lies on the platform comes from :mod:`pick`
(``parcel_pose_base``). Where the table's place region is relative to the
robot comes from the scene (``site().tables[target]``) and the base pose
estimate (``robot_pose_est``): the drop point is the region's centre when it lies
within ``max_reach_error_m`` of the arm's comfortable reach, else the point
of the region (shrunk by half a parcel) nearest that reach. After releasing, the arm retracts to the look pose
and the marker must be seen within ``verify_tol_m`` of the drop point.
"""

from __future__ import annotations

import math

import numpy as np
from reparto.framework.skill import Param, Port, Status
from reparto.framework.world import Pose2D

from .lib import arm_kinematics as ak
from .lib.arm_motion import (
    ScriptedSkill,
    look_pose_rad,
    square_yaw,
    stow_pose_rad,
    yaw_of,
)
from .lib.fiducials import MarkerDetector
from .lib.parcel import parcel_from_marker

__all__ = ["Place", "drop_point_in_region", "choose_drop_point"]


def drop_point_in_region(center_xy, size_xy, margin_m: float, preferred_xy) -> np.ndarray:
    """The point of the axis-aligned region (world frame, shrunk by
    ``margin_m`` on every side) nearest ``preferred_xy``."""
    c, h = np.asarray(center_xy, float), np.maximum(np.asarray(size_xy, float) / 2.0 - margin_m, 0.0)
    return np.clip(np.asarray(preferred_xy, float), c - h, c + h)


def choose_drop_point(center_xy, size_xy, margin_m: float, preferred_xy, max_shift_m: float) -> np.ndarray:
    """Where to put the parcel down (world frame): the region's centre when
    it lies within ``max_shift_m`` of the arm's ``preferred_xy``, else the
    point of the region (shrunk by ``margin_m``) nearest ``preferred_xy``."""
    c = np.asarray(center_xy, float)
    if float(np.linalg.norm(c - np.asarray(preferred_xy, float))) <= max_shift_m:
        return c
    return drop_point_in_region(center_xy, size_xy, margin_m, preferred_xy)


class Place(ScriptedSkill):
    """Put the carried parcel down on a table and verify it with the camera."""

    name = "place"
    params = {
        "target": Param(str, doc="table to put the parcel on (a table of the scene)", refers="table"),
        "reach_m": Param(float, 0.22, "preferred drop distance ahead of the arm base", min=0.1, max=0.3, unit="m"),
        "max_reach_error_m": Param(
            float, 0.06, "how far the region may lie from the preferred reach", min=0.0, max=0.3, unit="m"
        ),
        "verify_tol_m": Param(
            float, 0.03, "how close to the drop point the marker must be seen", min=0.005, max=0.2, unit="m"
        ),
        "verify": Param(bool, True, "check the result with the camera"),
        "arm_speed_rad_s": Param(float, 1.2, "joint speed limit", min=0.1, max=3.0, unit="rad/s"),
        "time_limit_s": Param(float, 60.0, "give up after this long", min=1.0, unit="s"),
    }
    reads = {
        "carrying": Port((int, type(None)), "marker id of the parcel on the platform"),
        "parcel_pose_base": Port(np.ndarray, "T_base_parcel on the platform, from pick"),
        "robot_pose_est": Port(Pose2D, "base pose estimate in the world"),
    }
    writes = {
        "carrying": Port((int, type(None)), "None once placed"),
        "parcel_pose_est": Port((np.ndarray, type(None)), "T_world_parcel as seen after placing"),
        "parcel_pose_base": Port(np.ndarray, "T_base_parcel as seen after placing"),
    }
    failures = {
        "not_carrying": "nothing on the platform (`carrying` is None)",
        "unknown_table": "`target` is not a table of the scene",
        "no_pose_estimate": "`robot_pose_est` is unset (localize first)",
        "no_parcel_pose": "`parcel_pose_base` is unset",
        "unreachable": "the place region or a pose on the way is out of the arm's reach",
        "grasp_failed": "the fingers closed on nothing on the platform",
        "dropped": "the finger gap closed while carrying to the table",
        "not_verified": "the camera does not see the marker within `verify_tol_m` of the drop point",
        "timeout": "over `time_limit_s`",
    }

    def script(self):
        world = self.world
        robot, site, grasps, motion = self.begin_arm_work(self.p.arm_speed_rad_s)
        size = site.parcel_size_m
        marker_id = self.bb_get("carrying")
        if marker_id is None:
            return self.fail("not_carrying", "nothing on the platform (carrying is None)")
        table = site.tables.get(self.p.target)
        if table is None:
            return self.fail(
                "unknown_table", f"{self.p.target!r} is not a table of the scene ({', '.join(sorted(site.tables))})"
            )
        est = self.bb_get("robot_pose_est")
        if est is None:
            return self.fail("no_pose_estimate", "robot_pose_est is unset; localize first")
        T_on_platform = self.bb_get("parcel_pose_base")
        if T_on_platform is None:
            return self.fail("no_parcel_pose", "parcel_pose_base is unset")

        T_Ab = np.linalg.inv(robot.T_base_armbase)
        T_world_base = est.matrix()
        # Drop point: the region's centre if the arm reaches it comfortably, else the region point nearest its reach.
        pref_world = T_world_base @ robot.T_base_armbase @ np.array([self.p.reach_m, 0.0, 0.0, 1.0])
        drop_xy = choose_drop_point(
            table.place_center_xy_m, table.place_size_xy_m, size / 2 + 0.01, pref_world[:2], self.p.max_reach_error_m
        )
        miss = float(np.linalg.norm(drop_xy - pref_world[:2]))
        if miss > self.p.max_reach_error_m:
            return self.fail(
                "unreachable", f"{self.p.target}'s place region is {miss:.2f} m from the arm's reach; park nearer"
            )
        base_z = float(T_world_base[2, 3])
        p_drop = (
            T_Ab @ np.linalg.inv(T_world_base) @ np.array([drop_xy[0], drop_xy[1], table.top_height_m - base_z, 1.0])
        )[:3]
        p_drop[2] += size / 2 + 0.005 + 0.004  # grasp point 5 mm above centre, 4 mm clearance
        p_pick = (T_Ab @ np.asarray(T_on_platform, float))[:3, 3] + np.array([0.0, 0.0, 0.005])
        pick_yaw = square_yaw(yaw_of(T_Ab @ T_on_platform) - math.atan2(p_pick[1], p_pick[0])) + math.atan2(
            p_pick[1], p_pick[0]
        )
        drop_yaw = math.atan2(p_drop[1], p_drop[0])

        sols = {}
        for key, p, yaw in (
            ("over_pick", p_pick + [0, 0, 0.05], pick_yaw),
            ("pick", p_pick, pick_yaw),
            ("over_drop", p_drop + [0, 0, 0.03], drop_yaw),
            ("drop", p_drop, drop_yaw),
        ):
            sols[key] = grasps.ik(p, yaw, q_near_rad=sols.get("over_" + key, ak.IKResult(False)).q_rad)
        sols["carry_a"] = grasps.carry(math.atan2(p_pick[1], p_pick[0]), pick_yaw)
        sols["carry_b"] = grasps.carry(math.atan2(p_drop[1], p_drop[0]), drop_yaw)
        bad = [k for k, r in sols.items() if not r.ok]
        if bad:
            return self.fail("unreachable", f"{', '.join(bad)}: {sols[bad[0]].reason}")

        open_w = min(robot.gripper_max_width_m, size + 0.02)
        world.set_gripper_width(open_w)
        yield from motion.move(sols["carry_a"].q_rad, sols["over_pick"].q_rad)
        yield from motion.move_line(sols["over_pick"].q_rad, p_pick, pick_yaw, sols["pick"].q_rad)
        gap = yield from self.close_gripper(1.0)
        if gap < 0.6 * size:
            world.set_gripper_width(open_w)
            yield from motion.move(sols["over_pick"].q_rad, sols["carry_a"].q_rad, stow_pose_rad(robot))
            return self.fail("grasp_failed", f"fingers closed to {gap * 1000:.0f} mm on the platform")
        yield from motion.move_line(sols["pick"].q_rad, p_pick + [0, 0, 0.05], pick_yaw, sols["over_pick"].q_rad)
        yield from motion.move(sols["carry_a"].q_rad, sols["carry_b"].q_rad, sols["over_drop"].q_rad)
        if world.joint_states().gripper_width_m < 0.6 * size:
            return self.fail("dropped", "finger gap closed while carrying to the table")
        yield from motion.move_line(sols["over_drop"].q_rad, p_drop, drop_yaw, sols["drop"].q_rad)
        world.set_gripper_width(open_w)
        yield from self.wait_s(0.6)
        yield from motion.move_line(sols["drop"].q_rad, p_drop + [0, 0, 0.03], drop_yaw, sols["over_drop"].q_rad)
        self.bb_set("carrying", None)

        if self.p.verify:
            yield from motion.move(look_pose_rad(robot))
            yield from self.wait_s(0.3)
            frame = world.capture_frame()
            det = MarkerDetector().find(frame.rgb, int(marker_id), frame.K, site.marker_length_m)
            if det is None or det.T_camera_marker is None:
                yield from motion.move(stow_pose_rad(robot))
                return self.fail("not_verified", f"marker {marker_id} not seen after placing")
            T_base_parcel = parcel_from_marker(
                robot.T_base_armbase @ frame.T_armbase_camera @ det.T_camera_marker, size
            )
            T_world_parcel = T_world_base @ T_base_parcel
            self.bb_set("parcel_pose_base", T_base_parcel)
            self.bb_set("parcel_pose_est", T_world_parcel)
            err = float(np.linalg.norm(T_world_parcel[:2, 3] - drop_xy))
            if err > self.p.verify_tol_m:
                yield from motion.move(stow_pose_rad(robot))
                return self.fail("not_verified", f"marker seen {err * 100:.1f} cm from the drop point")
            self.log(f"placed {marker_id} on {self.p.target}: seen {err * 1000:.0f} mm from the drop point")
        yield from motion.move(stow_pose_rad(robot))
        return Status.SUCCESS
