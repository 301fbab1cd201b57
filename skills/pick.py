"""pick: grasp the aligned parcel from the table and put it on the robot's
rear platform.

From the parcel pose that :mod:`align_with_aruco` wrote (``parcel_pose_base``,
the parcel in the base frame, valid while the base stands still) the arm
goes to a pre-grasp pose above the parcel, opens, descends, closes, checks
the grasp by the finger gap (a closed-on-nothing gripper reads ~0 m; one
closed on the parcel reads its width), lifts, checks again (``dropped``),
carries the parcel over its shoulder to the platform, lets go and stows.
The parcel is held by contact friction only.

The helpers the three manipulation skills share (scripted skill base, arm
motion, grasp geometry) live in :mod:`.lib.arm_motion`.
"""

from __future__ import annotations

import math

import numpy as np
from reparto.framework.skill import Param, Port, Status

from .lib.arm_motion import (
    ScriptedSkill,
    platform_slot_base,
    square_yaw,
    stow_pose_rad,
    yaw_of,
)

__all__ = ["Pick"]


class Pick(ScriptedSkill):
    """Pick the aligned parcel from the table and put it on the platform."""

    name = "pick"
    params = {
        "marker_id": Param(int, doc="ArUco id of the parcel (for the carrying record)", min=0, max=49, refers="marker"),
        "pregrasp_height_m": Param(
            float, 0.05, "height of the pre-grasp pose above the grasp", min=0.02, max=0.3, unit="m"
        ),
        "grasp_offset_m": Param(float, 0.005, "grasp point above the parcel centre", min=-0.03, max=0.03, unit="m"),
        "open_margin_m": Param(
            float, 0.02, "opening beyond the parcel width before descending", min=0.005, max=0.05, unit="m"
        ),
        "min_grasp_fraction": Param(
            float, 0.6, "finger gap / parcel width under which the grasp counts as failed", min=0.1, max=0.95
        ),
        "close_time_s": Param(float, 1.0, "time allowed for the fingers to close", min=0.2, max=5.0, unit="s"),
        "arm_speed_rad_s": Param(float, 1.2, "joint speed limit", min=0.1, max=3.0, unit="rad/s"),
        "time_limit_s": Param(float, 60.0, "give up after this long", min=1.0, unit="s"),
    }
    reads = {"parcel_pose_base": Port(np.ndarray, "T_base_parcel from align_with_aruco (4x4, metres)")}
    writes = {
        "carrying": Port((int, type(None)), "marker id of the parcel on the platform, or None"),
        "parcel_pose_base": Port(np.ndarray, "T_base_parcel: on the platform after a pick"),
    }
    failures = {
        "no_parcel_pose": "`parcel_pose_base` is unset (align first)",
        "unreachable": "no arm solution for the grasp, the descent or the platform slot",
        "grasp_failed": "the arm was blocked descending or the fingers closed below `min_grasp_fraction`",
        "dropped": "the finger gap closed after lifting or while carrying",
        "timeout": "over `time_limit_s`",
    }

    def script(self):
        world = self.world
        robot, site, grasps, motion = self.begin_arm_work(self.p.arm_speed_rad_s)
        size = site.parcel_size_m

        T_base_parcel = self.bb_get("parcel_pose_base")
        if T_base_parcel is None:
            return self.fail("no_parcel_pose", "run align_with_aruco first (parcel_pose_base is unset)")
        T_armbase_parcel = np.linalg.inv(robot.T_base_armbase) @ np.asarray(T_base_parcel, float)
        p_grasp = T_armbase_parcel[:3, 3] + np.array([0.0, 0.0, self.p.grasp_offset_m])
        # Tool x along a face normal near the arm plane; the fingers (tool y) close across the other two faces.
        az = math.atan2(p_grasp[1], p_grasp[0])
        yaw = az + square_yaw(yaw_of(T_armbase_parcel) - az)
        q_now = motion.q()
        pre = grasps.ik(p_grasp + [0, 0, self.p.pregrasp_height_m], yaw, q_near_rad=q_now)
        grasp = grasps.ik(p_grasp, yaw, q_near_rad=pre.q_rad if pre.ok else q_now)
        if not (pre.ok and grasp.ok):
            return self.fail(
                "unreachable",
                f"grasp at {np.round(p_grasp, 3).tolist()} m in the arm base frame: {pre.reason or grasp.reason}",
            )
        descend = motion.line(pre.q_rad, p_grasp, yaw)
        if descend is None:
            return self.fail("unreachable", "descent line leaves the workspace")

        world.set_gripper_width(min(robot.gripper_max_width_m, size + self.p.open_margin_m))
        if not (yield from motion.move(pre.q_rad)):
            return self.fail(
                "unreachable", f"arm blocked on the way to pre-grasp ({motion.last_error_rad:.2f} rad off)"
            )
        if not (yield from motion.move(*descend)):
            return self.fail("grasp_failed", "arm blocked while descending")
        gap = yield from self.close_gripper(self.p.close_time_s)
        if gap < self.p.min_grasp_fraction * size:
            world.set_gripper_width(robot.gripper_max_width_m)
            yield from motion.move(pre.q_rad)
            return self.fail("grasp_failed", f"fingers closed to {gap * 1000:.0f} mm (parcel {size * 1000:.0f} mm)")
        self.log(f"grasped: finger gap {gap * 1000:.1f} mm")

        # Lift, carry over the shoulder, set down on the platform.
        slot_base = platform_slot_base(robot, grasps.model)
        p_slot = (np.linalg.inv(robot.T_base_armbase) @ np.append(slot_base, 1.0))[:3]
        p_slot[2] += size / 2 + self.p.grasp_offset_m + 0.005
        slot_yaw = math.atan2(p_slot[1], p_slot[0])  # tool x in the arm plane
        lift = grasps.ik(p_grasp + [0, 0, self.p.pregrasp_height_m], yaw, q_near_rad=grasp.q_rad)
        over = grasps.ik(p_slot + [0, 0, 0.05], slot_yaw)
        down = grasps.ik(p_slot, slot_yaw, q_near_rad=over.q_rad if over.ok else None)
        carry_a = grasps.carry(float(grasp.q_rad[0]), yaw, lift.q_rad if lift.ok else None)
        carry_b = grasps.carry(math.atan2(p_slot[1], p_slot[0]), slot_yaw, over.q_rad if over.ok else None)
        if not (lift.ok and over.ok and down.ok and carry_a.ok and carry_b.ok):
            why = next(r.reason for r in (lift, over, down, carry_a, carry_b) if not r.ok)
            return self.fail("unreachable", f"platform slot {np.round(p_slot, 3).tolist()}: {why}")
        yield from motion.move_line(grasp.q_rad, p_grasp + [0, 0, self.p.pregrasp_height_m], yaw, lift.q_rad)
        gap = world.joint_states().gripper_width_m
        if gap < self.p.min_grasp_fraction * size:
            return self.fail("dropped", f"finger gap {gap * 1000:.0f} mm after lifting")
        yield from motion.move(carry_a.q_rad, carry_b.q_rad, over.q_rad)
        gap = world.joint_states().gripper_width_m
        if gap < self.p.min_grasp_fraction * size:
            return self.fail("dropped", f"finger gap {gap * 1000:.0f} mm while carrying")
        yield from motion.move_line(over.q_rad, p_slot, slot_yaw, down.q_rad)
        world.set_gripper_width(min(robot.gripper_max_width_m, size + self.p.open_margin_m))
        yield from self.wait_s(0.6)
        yield from motion.move(over.q_rad, carry_b.q_rad, stow_pose_rad(robot))

        T_base_on_platform = np.eye(4)
        c, s = math.cos(yaw_of(robot.T_base_armbase) + slot_yaw), math.sin(yaw_of(robot.T_base_armbase) + slot_yaw)
        T_base_on_platform[:2, :2] = [[c, -s], [s, c]]
        T_base_on_platform[:3, 3] = [slot_base[0], slot_base[1], slot_base[2] + size / 2]
        self.bb_set("parcel_pose_base", T_base_on_platform)
        self.bb_set("carrying", self.p.marker_id)
        return Status.SUCCESS
