"""What the three manipulation skills (align_with_aruco, pick, place) share:
the generator-scripted skill base, joint-space arm motion with a speed
limit, and the grasp geometry on top of :mod:`.arm_kinematics`.

Frames follow :mod:`reparto.framework.world`: ``base`` (the base footprint,
x forward, z up), ``armbase`` (DH frame 0 of the arm), ``tool`` (DH frame 5,
the grasp point between the finger pads). Joint values are the DH variables
of the z-up Table 1 (``q = 0``: the arm straight up). Metres, radians,
seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from reparto.framework.skill import Skill, Status
from reparto.framework.world import BodyTwist, RobotInfo, SiteInfo

from . import arm_kinematics as ak

__all__ = [
    "stow_pose_rad",
    "look_pose_rad",
    "search_poses_rad",
    "Grasps",
    "yaw_of",
    "square_yaw",
    "platform_slot_base",
    "ScriptedSkill",
    "ArmMotion",
]


def _arm_pose(robot, key: str, what: str) -> np.ndarray:
    """``RobotInfo.extras[key]``: an arm pose of the robot's own (5 joint
    values, rad), declared once in its description; ValueError if none."""
    q = (robot.extras or {}).get(key)
    if q is None or len(q) != 5:
        raise ValueError(f"the robot declares no {what} (RobotInfo.extras[{key!r}])")
    return np.asarray(q, dtype=float)


def stow_pose_rad(robot) -> np.ndarray:
    """The robot's travel posture (``RobotInfo.extras["stow_pose_rad"]``):
    the arm folded back over the base, the camera looking forward-down,
    nothing beyond the footprint."""
    return _arm_pose(robot, "stow_pose_rad", "stow pose")


def look_pose_rad(robot) -> np.ndarray:
    """The robot's look pose (``RobotInfo.extras["camera_look_pose_rad"]``):
    the wrist camera looking down at a table's place region from its
    approach pose."""
    return _arm_pose(robot, "camera_look_pose_rad", "camera look pose")


def search_poses_rad(robot) -> list[np.ndarray]:
    """The other looks a marker search tries besides the look pose
    (``RobotInfo.extras["camera_search_poses_rad"]``, the youBot's: nearer
    and farther); none declared: none."""
    poses = (robot.extras or {}).get("camera_search_poses_rad") or ()
    if any(len(q) != 5 for q in poses):
        raise ValueError("RobotInfo.extras['camera_search_poses_rad']: each pose has 5 joint values")
    return [np.asarray(q, dtype=float) for q in poses]


@dataclass(frozen=True)
class Grasps:
    """The skills' grasp IK for one robot: top-down, tilted outwards up to
    the robot's ``max_grasp_tilt_rad`` when needed (tool x at the yaw; the
    fingers close along tool y), and the carry point it turns a load at
    (``carry_point_m``: distance from the arm axis and height above the arm
    base, compact and clear of the platform). Both come from the robot's
    description (``RobotInfo.extras``)."""

    model: ak.ArmModel
    max_tilt_rad: float
    carry_radius_m: float
    carry_height_m: float

    @classmethod
    def of(cls, robot: RobotInfo, model: ak.ArmModel) -> Grasps:
        extras = robot.extras or {}
        tilt, carry = extras.get("max_grasp_tilt_rad"), extras.get("carry_point_m")
        if tilt is None or carry is None or len(carry) != 2:
            raise ValueError(
                "the robot declares no grasp limits (RobotInfo.extras['max_grasp_tilt_rad'] and ['carry_point_m'])"
            )
        return cls(model, float(tilt), float(carry[0]), float(carry[1]))

    def ik(self, p_armbase_tool, yaw_rad: float, q_near_rad=None) -> ak.IKResult:
        """A top-down grasp of the tool point ``p_armbase_tool`` (metres, arm base frame)."""
        return ak.top_down_grasp(
            p_armbase_tool, yaw_rad, self.model, q_near_rad=q_near_rad, max_tilt_rad=self.max_tilt_rad
        )

    def carry(self, azimuth_rad: float, yaw_rad: float, q_near=None) -> ak.IKResult:
        """Top-down tool at the carry point in the arm plane at ``azimuth_rad``."""
        r, h = self.carry_radius_m, self.carry_height_m
        return self.ik([r * math.cos(azimuth_rad), r * math.sin(azimuth_rad), h], yaw_rad, q_near_rad=q_near)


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
        limit_s = self.p.time_limit_s if "time_limit_s" in self.params else math.inf
        self._deadline_s = self.world.time_s() + limit_s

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
            self.world.set_arm_targets(self.world.joint_states().positions[:5])

    def script(self):
        raise NotImplementedError
        yield  # pragma: no cover

    def begin_arm_work(self, speed_rad_s: float = 1.2) -> tuple[RobotInfo, SiteInfo, Grasps, ArmMotion]:
        """What every manipulation script starts with: the base held still,
        and the robot, the site, its grasps (with its arm model) and an arm
        motion at ``speed_rad_s``."""
        robot, site = self.world.robot(), self.world.site()
        grasps = Grasps.of(robot, ak.arm_model_from_robot_info(robot))
        motion = ArmMotion(self.world, grasps, speed_rad_s)
        self.world.set_base_twist(BodyTwist())
        return robot, site, grasps, motion

    def close_gripper(self, seconds: float):
        """Generator: close the fingers and wait ``seconds``; returns the
        finger gap then, metres (about 0 on nothing, the parcel's width on
        a parcel)."""
        self.world.set_gripper_width(0.0)
        yield from self.wait_s(seconds)
        return self.world.joint_states().gripper_width_m

    def wait_s(self, seconds: float):
        """Yield for ``seconds`` of world time."""
        end = self.world.time_s() + seconds
        while self.world.time_s() < end - 1e-9:
            yield


class ArmMotion:
    """Joint-space moves through waypoints at a bounded joint speed
    (smoothstep profile per segment), with a settle check (every joint
    within ``tol_rad`` of the goal); straight tool lines by ``grasps``' IK."""

    def __init__(
        self, world, grasps: Grasps, speed_rad_s: float = 1.2, tol_rad: float = 0.03, settle_timeout_s: float = 2.0
    ):
        self.world, self.grasps, self.model = world, grasps, grasps.model
        self.speed, self.tol, self.settle_timeout = speed_rad_s, tol_rad, settle_timeout_s
        self.last_error_rad = 0.0

    def q(self) -> np.ndarray:
        return np.asarray(self.world.joint_states().positions, float)[:5]

    def move(self, *waypoints):
        """Generator: go through ``waypoints`` (each 5 joint values, rad);
        returns True when settled at the last one, False when it did not get
        there within the settle timeout (blocked)."""
        t0 = self.world.time_s()
        plan = []  # (t_start, t_end, q_from, q_to)
        t, prev = t0, self.q()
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

    def move_line(self, q_from, p_to_armbase, yaw_rad: float, q_fallback):
        """Generator: the tool along the straight line from FK(``q_from``) to
        ``p_to_armbase`` (top-down, tool x at ``yaw_rad``) or, where that line
        leaves the workspace, a joint-space move to ``q_fallback``; returns
        as :meth:`move`."""
        return (yield from self.move(*(self.line(q_from, p_to_armbase, yaw_rad) or [q_fallback])))

    def line(self, q_from, p_to_armbase, yaw_rad: float, steps: int = 6):
        """Waypoints along a straight tool line from FK(q_from) to
        ``p_to_armbase`` (top-down, tool x at ``yaw_rad``); None if any
        point is unreachable."""
        p_from = ak.forward_kinematics(q_from, self.model)[:3, 3]
        qs, q_prev = [], np.asarray(q_from, float)
        for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
            res = self.grasps.ik(p_from + (np.asarray(p_to_armbase) - p_from) * s, yaw_rad, q_near_rad=q_prev)
            if not res.ok:
                return None
            qs.append(res.q_rad)
            q_prev = res.q_rad
        return qs
