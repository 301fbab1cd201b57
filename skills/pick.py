"""pick: grasp the aligned parcel from the table and put it on the robot's
rear platform.

From the parcel pose that :mod:`align_with_aruco` wrote (``parcel_pose_base``,
the parcel in the base frame, valid while the base stands still) the arm
goes to a pre-grasp pose above the parcel, opens, descends, closes, checks
the grasp by the finger gap (a closed-on-nothing gripper reads ~0 m; one
closed on the parcel reads its width), lifts, checks again (``dropped``),
carries the parcel over its shoulder to the platform, lets go and stows.
The parcel is held by contact friction only.

This module also holds what the three manipulation skills share: the
generator-scripted skill base (:class:`ScriptedSkill`), joint-space motion
with a speed limit (:class:`ArmMotion`) and the grasp geometry.
"""

from __future__ import annotations

import math

import numpy as np

from reparto.framework.skill import Param, Port, Skill, Status
from reparto.framework.world import BodyTwist, Pose2D

from .lib import arm_kinematics as ak

__all__ = ["Pick", "grasp_ik", "ScriptedSkill", "ArmMotion", "STOW_Q_RAD", "platform_slot_base", "T_from_pose2d", "yaw_of"]

STOW_Q_RAD = np.array([0.0, -0.35, 2.2, 1.1, 0.0])
"""Travel posture in the z-up DH convention: the arm folded back over the
base, the camera looking forward-down, nothing beyond the footprint."""

CARRY_RADIUS_M, CARRY_HEIGHT_M = 0.15, 0.10
"""Tool position (distance from the arm axis, height above the arm base)
while turning the arm with a load: compact and clear of the platform."""

_ZERO_TWIST = BodyTwist()


MAX_TILT_RAD = 0.6
"""How far a grasp may tilt from vertical to reach farther or higher."""


def grasp_ik(p_armbase_tool, yaw_rad, model, q_near_rad=None) -> ak.IKResult:
    """The skills' grasp IK: top-down, tilted outwards up to MAX_TILT_RAD
    when needed (tool x at ``yaw_rad``; the fingers close along tool y)."""
    return ak.top_down_grasp(p_armbase_tool, yaw_rad, model, q_near_rad=q_near_rad, max_tilt_rad=MAX_TILT_RAD)


def carry_pose(model: ak.ArmModel, azimuth_rad: float, yaw_rad: float, q_near=None) -> ak.IKResult:
    """Top-down tool at the carry point in the arm plane at ``azimuth_rad``."""
    p = [CARRY_RADIUS_M * math.cos(azimuth_rad), CARRY_RADIUS_M * math.sin(azimuth_rad), CARRY_HEIGHT_M]
    return grasp_ik(p, yaw_rad, model, q_near_rad=q_near)


def T_from_pose2d(pose: Pose2D, z_m: float = 0.0) -> np.ndarray:
    """A planar pose as a 4x4 transform (z up)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = [pose.x, pose.y, z_m]
    return T


def yaw_of(T: np.ndarray) -> float:
    """Heading of a transform's x axis about z, radians."""
    return math.atan2(T[1, 0], T[0, 0])


def square_yaw(yaw_rad: float) -> float:
    """A square parcel looks the same every quarter turn: wrap to [-pi/4, pi/4)."""
    return (yaw_rad + math.pi / 4) % (math.pi / 2) - math.pi / 4


def platform_slot_base(robot, model: ak.ArmModel, margin_rad: float = 0.12) -> np.ndarray:
    """Where on the rear platform the parcel goes (x, y of its centre in the
    base frame, z of the platform top): the point of the platform's centre
    line the arm reaches with ``q1`` just inside its limit (the arm cannot
    turn a full half-turn)."""
    T_bp, T_ba = robot.T_base_platform, robot.T_base_armbase
    q1 = min(abs(model.lower_rad[0]), abs(model.upper_rad[0])) - margin_rad
    dx = T_bp[0, 3] - T_ba[0, 3]  # negative: behind the arm
    y = T_ba[1, 3] + abs(dx) * math.tan(math.pi - q1)
    return np.array([T_bp[0, 3], y, T_bp[2, 3]])


class ScriptedSkill(Skill):
    """A skill whose behaviour is one generator, :meth:`script`: it yields
    (``None``) to wait for the next tick and returns the final Status. Reads
    like the procedure it is, and ticks like the state machine it must be."""

    def on_start(self) -> None:
        self._script = self.script()
        self._deadline_s = self.world.time_s() + getattr(self.p, "time_limit_s", math.inf)

    def on_tick(self) -> Status:
        if self.world.time_s() > self._deadline_s:
            return self.fail("timeout", f"over the time limit of {self.p.time_limit_s:g} s")
        try:
            next(self._script)
        except StopIteration as done:
            return done.value if isinstance(done.value, Status) else Status.SUCCESS
        return Status.RUNNING

    def on_stop(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.world is not None:
            # Preempted: hold the arm where it is.
            self.world.set_arm_targets(self.world.joint_states().positions)

    def script(self):
        raise NotImplementedError
        yield  # pragma: no cover

    def wait_s(self, seconds: float):
        """Yield for ``seconds`` of world time."""
        end = self.world.time_s() + seconds
        while self.world.time_s() < end - 1e-9:
            yield


class ArmMotion:
    """Joint-space moves through waypoints at a bounded joint speed, with a
    settle check (positions within ``tol_rad`` of the goal)."""

    def __init__(self, world, model: ak.ArmModel, speed_rad_s: float = 1.2, tol_rad: float = 0.03, settle_timeout_s: float = 2.0):
        self.world, self.model = world, model
        self.speed, self.tol, self.settle_timeout = speed_rad_s, tol_rad, settle_timeout_s
        self.last_error_rad = 0.0

    def q(self) -> np.ndarray:
        return np.asarray(self.world.joint_states().positions, float)[:5]

    def move(self, *waypoints):
        """Generator: go through ``waypoints`` (each 5 joint values, rad);
        returns True when settled at the last one, False when it did not get
        there within the settle timeout (blocked)."""
        start = self.q()
        t0 = self.world.time_s()
        plan = []  # (t_end, q_from, q_to)
        t = t0
        prev = start
        for w in waypoints:
            w = np.clip(np.asarray(w, float), self.model.lower_rad, self.model.upper_rad)
            dur = max(float(np.max(np.abs(w - prev))) / self.speed, 0.05)
            plan.append((t, t + dur, prev, w))
            t += dur
            prev = w
        goal = prev
        while True:
            now = self.world.time_s()
            for ta, tb, qa, qb in plan:
                if now <= tb:
                    s = min(max((now - ta) / (tb - ta), 0.0), 1.0)
                    target = qa + (qb - qa) * (3 * s * s - 2 * s * s * s)
                    break
            else:
                target = goal
            self.world.set_arm_targets(target)
            if now >= t:
                self.last_error_rad = float(np.max(np.abs(self.q() - goal)))
                if self.last_error_rad < self.tol:
                    return True
                if now > t + self.settle_timeout:
                    return False
            yield

    def line(self, q_from, p_to_armbase, yaw_rad: float, steps: int = 6):
        """Waypoints along a straight tool line from FK(q_from) to
        ``p_to_armbase`` (top-down, tool x at ``yaw_rad``); None if any
        point is unreachable."""
        p_from = ak.forward_kinematics(q_from, self.model)[:3, 3]
        qs, q_prev = [], np.asarray(q_from, float)
        for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
            res = grasp_ik(p_from + (np.asarray(p_to_armbase) - p_from) * s, yaw_rad, self.model, q_near_rad=q_prev)
            if not res.ok:
                return None
            qs.append(res.q_rad)
            q_prev = res.q_rad
        return qs


class Pick(ScriptedSkill):
    """Pick the aligned parcel from the table and put it on the platform."""

    name = "pick"
    params = {
        "marker_id": Param(int, doc="ArUco id of the parcel (for the carrying record)", min=0, max=49),
        "pregrasp_height_m": Param(float, 0.05, "height of the pre-grasp pose above the grasp", min=0.02, max=0.3, unit="m"),
        "grasp_offset_m": Param(float, 0.005, "grasp point above the parcel centre", min=-0.03, max=0.03, unit="m"),
        "open_margin_m": Param(float, 0.02, "opening beyond the parcel width before descending", min=0.005, max=0.05, unit="m"),
        "min_grasp_fraction": Param(float, 0.6, "finger gap / parcel width under which the grasp counts as failed", min=0.1, max=0.95),
        "close_time_s": Param(float, 1.0, "time allowed for the fingers to close", min=0.2, max=5.0, unit="s"),
        "arm_speed_rad_s": Param(float, 1.2, "joint speed limit", min=0.1, max=3.0, unit="rad/s"),
        "time_limit_s": Param(float, 60.0, "give up after this long", min=1.0, unit="s"),
    }
    reads = {"parcel_pose_base": Port(np.ndarray, "T_base_parcel from align_with_aruco (4x4, metres)")}
    writes = {
        "carrying": Port((int, type(None)), "marker id of the parcel on the platform, or None"),
        "parcel_pose_base": Port(np.ndarray, "T_base_parcel: on the platform after a pick"),
    }

    def script(self):
        world = self.world
        robot = world.robot()
        site = world.site()
        model = ak.arm_model_from_robot_info(robot)
        motion = ArmMotion(world, model, self.p.arm_speed_rad_s)
        size = site.parcel_size_m
        world.set_base_twist(_ZERO_TWIST)

        T_base_parcel = self.bb_get("parcel_pose_base")
        if T_base_parcel is None:
            return self.fail("no_parcel_pose", "run align_with_aruco first (parcel_pose_base is unset)")
        T_armbase_parcel = np.linalg.inv(robot.T_base_armbase) @ np.asarray(T_base_parcel, float)
        p_grasp = T_armbase_parcel[:3, 3] + np.array([0.0, 0.0, self.p.grasp_offset_m])
        # Tool x along a face normal near the arm plane; the fingers (tool y) close across the other two faces.
        az = math.atan2(p_grasp[1], p_grasp[0])
        yaw = az + square_yaw(yaw_of(T_armbase_parcel) - az)
        q_now = motion.q()
        pre = grasp_ik(p_grasp + [0, 0, self.p.pregrasp_height_m], yaw, model, q_near_rad=q_now)
        grasp = grasp_ik(p_grasp, yaw, model, q_near_rad=pre.q_rad if pre.ok else q_now)
        if not (pre.ok and grasp.ok):
            return self.fail("unreachable", f"grasp at {np.round(p_grasp, 3).tolist()} m in the arm base frame: {pre.reason or grasp.reason}")
        descend = motion.line(pre.q_rad, p_grasp, yaw)
        if descend is None:
            return self.fail("unreachable", "descent line leaves the workspace")

        world.set_gripper_width(min(robot.gripper_max_width_m, size + self.p.open_margin_m))
        if not (yield from motion.move(pre.q_rad)):
            return self.fail("unreachable", f"arm blocked on the way to pre-grasp ({motion.last_error_rad:.2f} rad off)")
        if not (yield from motion.move(*descend)):
            return self.fail("grasp_failed", "arm blocked while descending")
        world.set_gripper_width(0.0)
        yield from self.wait_s(self.p.close_time_s)
        gap = world.joint_states().gripper_width_m
        if gap < self.p.min_grasp_fraction * size:
            world.set_gripper_width(robot.gripper_max_width_m)
            yield from motion.move(pre.q_rad)
            return self.fail("grasp_failed", f"fingers closed to {gap * 1000:.0f} mm (parcel {size * 1000:.0f} mm)")
        self.log(f"grasped: finger gap {gap * 1000:.1f} mm")

        # Lift, carry over the shoulder, set down on the platform.
        slot_base = platform_slot_base(robot, model)
        p_slot = (np.linalg.inv(robot.T_base_armbase) @ np.append(slot_base, 1.0))[:3]
        p_slot[2] += size / 2 + self.p.grasp_offset_m + 0.005
        slot_yaw = math.atan2(p_slot[1], p_slot[0])  # tool x in the arm plane
        lift = grasp_ik(p_grasp + [0, 0, self.p.pregrasp_height_m], yaw, model, q_near_rad=grasp.q_rad)
        over = grasp_ik(p_slot + [0, 0, 0.05], slot_yaw, model)
        down = grasp_ik(p_slot, slot_yaw, model, q_near_rad=over.q_rad if over.ok else None)
        carry_a = carry_pose(model, float(grasp.q_rad[0]), yaw, lift.q_rad if lift.ok else None)
        carry_b = carry_pose(model, math.atan2(p_slot[1], p_slot[0]), slot_yaw, over.q_rad if over.ok else None)
        if not (lift.ok and over.ok and down.ok and carry_a.ok and carry_b.ok):
            why = next(r.reason for r in (lift, over, down, carry_a, carry_b) if not r.ok)
            return self.fail("unreachable", f"platform slot {np.round(p_slot, 3).tolist()}: {why}")
        yield from motion.move(*(motion.line(grasp.q_rad, p_grasp + [0, 0, self.p.pregrasp_height_m], yaw) or [lift.q_rad]))
        gap = world.joint_states().gripper_width_m
        if gap < self.p.min_grasp_fraction * size:
            return self.fail("dropped", f"finger gap {gap * 1000:.0f} mm after lifting")
        yield from motion.move(carry_a.q_rad, carry_b.q_rad, over.q_rad)
        gap = world.joint_states().gripper_width_m
        if gap < self.p.min_grasp_fraction * size:
            return self.fail("dropped", f"finger gap {gap * 1000:.0f} mm while carrying")
        yield from motion.move(*(motion.line(over.q_rad, p_slot, slot_yaw) or [down.q_rad]))
        world.set_gripper_width(min(robot.gripper_max_width_m, size + self.p.open_margin_m))
        yield from self.wait_s(0.6)
        yield from motion.move(over.q_rad, carry_b.q_rad, STOW_Q_RAD)

        T_base_on_platform = np.eye(4)
        c, s = math.cos(yaw_of(robot.T_base_armbase) + slot_yaw), math.sin(yaw_of(robot.T_base_armbase) + slot_yaw)
        T_base_on_platform[:2, :2] = [[c, -s], [s, c]]
        T_base_on_platform[:3, 3] = [slot_base[0], slot_base[1], slot_base[2] + size / 2]
        self.bb_set("parcel_pose_base", T_base_on_platform)
        self.bb_set("carrying", self.p.marker_id)
        return Status.SUCCESS
