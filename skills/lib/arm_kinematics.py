"""Kinematics of the youBot's 5-DOF arm: Denavit-Hartenberg forward
kinematics and the thesis' geometric inverse kinematics, extended.

The arm's numbers (DH rows, joint limits) are not here: they are the
robot's, declared once in its description and read from
``World.robot()`` (:func:`arm_model_from_robot_info`).

The thesis (section 4.2.2, Table 1) describes the arm by five standard DH
rows ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = q_i + theta_offset_i``. Its inverse kinematics fixed ``q1 = 0``
and solved the planar shoulder-elbow-wrist chain through the wrist point
``p_m = p_5 - d_5 z_5``. Here ``q1`` is solved as well (the arm plane is the
vertical plane through the base axis that contains the target, facing it or,
"over the shoulder", facing away), both elbow branches are produced, joint
limits are checked and a target out of reach comes back as an
:class:`IKResult` with ``ok=False`` and a reason -- never as NaN.

Frames: ``armbase`` is DH frame 0 (z up, on the first joint's axis);
``tool`` is DH frame 5 (its origin is the grasp point between the finger
tips, ``z`` the approach direction). Lengths in metres, angles in radians.

Why these helpers: a 5-DOF arm cannot reach an arbitrary 6-DOF pose. Its
tool's approach axis always lies in the arm plane, so a grasp is naturally
described as *position + pitch of the approach in that plane + roll about
it*; :func:`solve_ik` takes that, and :func:`top_down_grasp` is the case the
skills use (approach straight down, fingers at a yaw around the vertical).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = [
    "DHRow",
    "ArmModel",
    "IKResult",
    "arm_model_from_robot_info",
    "dh_transform",
    "forward_kinematics",
    "link_frames",
    "solve_ik",
    "solve_ik_all",
    "ik_pose",
    "top_down_grasp",
    "within_limits",
]

# Numerical slack: a cosine this far beyond [-1, 1] is still taken as the
# boundary of the workspace (a fully stretched or folded elbow).
_ACOS_SLACK = 1e-9


@dataclass(frozen=True)
class DHRow:
    """One standard Denavit-Hartenberg row: ``theta = q + theta_offset_rad``."""

    theta_offset_rad: float
    d_m: float
    a_m: float
    alpha_rad: float


@dataclass(frozen=True)
class ArmModel:
    """A 5-DOF arm of the youBot family: its DH table and joint limits.

    ``lower_rad``/``upper_rad`` bound the DH joint variables ``q``. The
    solver assumes the structure of Table 1 (a vertical first axis, three
    parallel pitch axes, a roll axis along the approach); any lengths and
    offsets of that structure work.
    """

    dh: tuple[DHRow, ...]
    lower_rad: np.ndarray
    upper_rad: np.ndarray

    def with_limits(self, lower_rad, upper_rad) -> ArmModel:
        return replace(self, lower_rad=np.asarray(lower_rad, float), upper_rad=np.asarray(upper_rad, float))

    @property
    def upper_arm_m(self) -> float:
        return self.dh[1].a_m

    @property
    def forearm_m(self) -> float:
        return self.dh[2].a_m

    @property
    def wrist_to_tool_m(self) -> float:
        return self.dh[4].d_m


def arm_model_from_robot_info(info) -> ArmModel:
    """The arm model a robot declares in its :class:`RobotInfo`: the DH rows
    in ``extras["dh_theta_offset_d_a_alpha"]`` and its joint limits (the
    robot's own geometry, prior knowledge like the map: no copy of it here).
    ValueError if the robot declares no DH table."""
    rows = info.extras.get("dh_theta_offset_d_a_alpha") if info.extras else None
    if not rows:
        raise ValueError("the robot declares no arm DH table (RobotInfo.extras['dh_theta_offset_d_a_alpha'])")
    dh = tuple(DHRow(*map(float, r)) for r in rows)
    return ArmModel(
        dh=dh, lower_rad=np.asarray(info.arm_lower_rad, float), upper_rad=np.asarray(info.arm_upper_rad, float)
    )


@dataclass(frozen=True)
class IKResult:
    """An inverse-kinematics answer.

    ``ok`` with ``q_rad`` (5 joint values) when the target is reachable
    within the limits; otherwise ``q_rad`` is None and ``reason`` says why:
    ``out_of_reach`` (no arm configuration reaches it), ``joint_limits``
    (reachable only outside the joint ranges) or ``orientation`` (the
    requested approach axis is not in any arm plane through the target).
    """

    ok: bool
    q_rad: np.ndarray | None = None
    reason: str = ""
    elbow: str = ""  # "up" or "down"

    def __bool__(self) -> bool:
        return self.ok


def dh_transform(theta_rad: float, d_m: float, a_m: float, alpha_rad: float) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a 4x4 matrix."""
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    return np.array(
        [
            [ct, -st * ca, st * sa, a_m * ct],
            [st, ct * ca, -ct * sa, a_m * st],
            [0.0, sa, ca, d_m],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def link_frames(q_rad, model: ArmModel) -> list[np.ndarray]:
    """``[T_0_1, T_0_2, ..., T_0_5]``: every DH frame in the arm base frame."""
    T = np.eye(4)
    frames = []
    for qi, row in zip(q_rad, model.dh):
        T = T @ dh_transform(qi + row.theta_offset_rad, row.d_m, row.a_m, row.alpha_rad)
        frames.append(T)
    return frames


def forward_kinematics(q_rad, model: ArmModel) -> np.ndarray:
    """``T_armbase_tool`` for joint values ``q_rad`` (the product A1..A5)."""
    return link_frames(q_rad, model)[-1]


def within_limits(q_rad, model: ArmModel, tol_rad: float = 1e-9) -> bool:
    q = np.asarray(q_rad, float)
    return bool(np.all(q >= model.lower_rad - tol_rad) and np.all(q <= model.upper_rad + tol_rad))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _fit_to_limits(q: float, lo: float, hi: float) -> float | None:
    """``q`` or ``q +- 2 pi`` inside ``[lo, hi]``, else None."""
    for cand in (q, q - 2 * math.pi, q + 2 * math.pi):
        if lo - 1e-9 <= cand <= hi + 1e-9:
            return min(max(cand, lo), hi)
    return None


def _elbow_branch(shoulder, elbow, wrist, radial) -> str:
    """ "up" when the elbow is above the shoulder-wrist line (seen from the
    side the arm reaches towards), else "down"."""
    d = wrist - shoulder
    e = elbow - shoulder
    du, dh = float(np.dot(d, radial)), float(d[2])
    eu, eh = float(np.dot(e, radial)), float(e[2])
    cross = du * eh - dh * eu
    return "up" if (cross > 0) == (du >= 0) else "down"


def _plane_axes(q1: float, model: ArmModel):
    """Origin of frame 1 and its axes x1, y1, z1 in the arm base frame."""
    T01 = dh_transform(q1 + model.dh[0].theta_offset_rad, model.dh[0].d_m, model.dh[0].a_m, model.dh[0].alpha_rad)
    return T01[:3, 3], T01[:3, 0], T01[:3, 1], T01[:3, 2]


def solve_ik_all(
    p_armbase_tool,
    pitch_rad: float,
    roll_axis,
    model: ArmModel,
    q1_rad: float | None = None,
) -> tuple[list[IKResult], str]:
    """Every joint solution placing the tool at a point with a given pitch.

    ``p_armbase_tool``: target tool position (m) in the arm base frame.
    ``pitch_rad``: the approach axis' elevation in the arm plane, from the
    horizontal pointing from the base axis towards the target (``-pi/2``:
    straight down, ``0``: straight out, ``pi``: back towards the base), the
    same for both ``q1`` branches.
    ``roll_axis``: a 3-vector in the arm base frame the tool ``x`` axis
    should point along (projected onto the plane normal to the approach);
    None keeps ``q5 = 0``.
    ``q1_rad``: force the first joint (needed when the target lies on the
    base axis); default: both the facing and the over-the-shoulder branch.

    Returns the list of in-limit solutions and, if it is empty, the reason.
    """
    p = np.asarray(p_armbase_tool, float)
    l1, l2, d5 = model.upper_arm_m, model.forearm_m, model.wrist_to_tool_m
    r_xy = math.hypot(p[0], p[1])
    target_radial = None if r_xy < 1e-9 else np.array([p[0] / r_xy, p[1] / r_xy, 0.0])
    if q1_rad is not None:
        q1_candidates = [q1_rad]
    else:
        if r_xy < 1e-9:
            q1_candidates = [0.0, math.pi]
        else:
            az = math.atan2(p[1], p[0])
            q1_candidates = [az, _wrap(az + math.pi)]

    solutions: list[IKResult] = []
    geometric_hit = False
    for q1 in q1_candidates:
        o1, x1, y1, z1 = _plane_axes(q1, model)
        # Radial direction of this plane (away from the base axis) and up.
        radial = np.array([math.cos(q1), math.sin(q1), 0.0]) if target_radial is None else target_radial
        approach = math.cos(pitch_rad) * radial + np.array([0.0, 0.0, math.sin(pitch_rad)])
        wrist = p - d5 * approach
        w = wrist - o1
        wx, wy = float(np.dot(w, x1)), float(np.dot(w, y1))
        if abs(float(np.dot(w, z1))) > 1e-7:
            continue  # target off this arm plane (only with a forced q1)
        dist2 = wx * wx + wy * wy
        c3 = (dist2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if c3 > 1.0 + _ACOS_SLACK or c3 < -1.0 - _ACOS_SLACK:
            continue
        geometric_hit = True
        c3 = min(1.0, max(-1.0, c3))
        psi = math.atan2(float(np.dot(approach, y1)), float(np.dot(approach, x1)))
        for sign in (1.0, -1.0):
            q3 = sign * math.acos(c3)
            phi2 = math.atan2(wy, wx) - math.atan2(l2 * math.sin(q3), l1 + l2 * math.cos(q3))
            q2 = phi2 - model.dh[1].theta_offset_rad
            q4 = psi - phi2 - q3 - model.dh[3].theta_offset_rad + math.pi / 2
            q = [q1, q2, q3, q4, 0.0]
            q = [_wrap(v) for v in q]
            if roll_axis is not None:
                T4 = link_frames(q[:4] + [0.0], model)[3]
                ra = np.asarray(roll_axis, float)
                q[4] = math.atan2(float(np.dot(ra, T4[:3, 1])), float(np.dot(ra, T4[:3, 0])))
            fitted = [_fit_to_limits(v, lo, hi) for v, lo, hi in zip(q, model.lower_rad, model.upper_rad)]
            if any(v is None for v in fitted):
                continue
            q_arr = np.array(fitted, float)
            elbow_pt = o1 + l1 * (math.cos(phi2) * x1 + math.sin(phi2) * y1)
            solutions.append(IKResult(True, q_arr, "", _elbow_branch(o1, elbow_pt, wrist, radial)))
    if solutions:
        # Elbow-up first (clear of the table), then the facing branch.
        solutions.sort(key=lambda s: (s.elbow != "up",))
        return solutions, ""
    return [], ("joint_limits" if geometric_hit else "out_of_reach")


def solve_ik(
    p_armbase_tool,
    pitch_rad: float,
    roll_axis,
    model: ArmModel,
    q_near_rad=None,
    elbow: str | None = None,
    q1_rad: float | None = None,
) -> IKResult:
    """One solution of :func:`solve_ik_all`: the one nearest ``q_near_rad``
    if given, else elbow-up facing the target. ``elbow`` ("up"/"down")
    restricts the branch."""
    sols, reason = solve_ik_all(p_armbase_tool, pitch_rad, roll_axis, model, q1_rad)
    if elbow is not None:
        sols = [s for s in sols if s.elbow == elbow]
        if not sols and not reason:
            reason = "joint_limits"
    if not sols:
        return IKResult(False, None, reason)
    if q_near_rad is not None:
        qn = np.asarray(q_near_rad, float)
        return min(sols, key=lambda s: float(np.sum((s.q_rad - qn) ** 2)))
    return sols[0]


def ik_pose(T_armbase_tool, model: ArmModel, q_near_rad=None, tol_rad: float = 1e-6) -> IKResult:
    """Solve for a full tool pose; ``orientation`` if its approach axis
    cannot lie in the arm plane through its position."""
    T = np.asarray(T_armbase_tool, float)
    p, z, x = T[:3, 3], T[:3, 2], T[:3, 0]
    r_xy = math.hypot(p[0], p[1])
    if r_xy < 1e-9:
        return IKResult(False, None, "orientation")
    radial = np.array([p[0] / r_xy, p[1] / r_xy, 0.0])
    normal = np.cross(np.array([0.0, 0.0, 1.0]), radial)
    if abs(float(np.dot(z, normal))) > tol_rad:
        return IKResult(False, None, "orientation")
    pitch = math.atan2(float(z[2]), float(np.dot(z, radial)))
    return solve_ik(p, pitch, x, model, q_near_rad)


def top_down_grasp(
    p_armbase_tool,
    yaw_rad: float,
    model: ArmModel,
    q_near_rad=None,
    symmetric: bool = True,
    max_tilt_rad: float = 0.0,
) -> IKResult:
    """Tool at ``p_armbase_tool`` approaching straight down, its ``x`` axis
    at ``yaw_rad`` about the vertical (arm base frame). A parallel gripper
    is symmetric, so ``yaw + pi`` is tried too and the one inside the
    limits (nearest ``q_near_rad``) is returned.

    With ``max_tilt_rad > 0``, a target too far or too high for a vertical
    approach is tried with the approach tilted outwards (away from the base
    axis, by 0.1 rad steps) when the tool ``x`` axis lies within 10 deg of
    the arm plane, so the fingers still close horizontally across the
    same two faces."""
    yaws = [yaw_rad, yaw_rad + math.pi] if symmetric else [yaw_rad]
    results = []
    reason = "out_of_reach"
    for yaw in yaws:
        axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        res = solve_ik(p_armbase_tool, -math.pi / 2, axis, model, q_near_rad)
        if res.ok:
            results.append(res)
        else:
            reason = res.reason
    p = np.asarray(p_armbase_tool, float)
    if not results and max_tilt_rad > 0 and math.hypot(p[0], p[1]) > 1e-6:
        az = math.atan2(p[1], p[0])
        radial = np.array([math.cos(az), math.sin(az), 0.0])
        for tilt in np.arange(0.1, max_tilt_rad + 1e-9, 0.1):
            pitch = -math.pi / 2 + tilt
            a = math.cos(pitch) * radial + np.array([0.0, 0.0, math.sin(pitch)])
            for yaw in yaws:
                x = np.array([math.cos(yaw), math.sin(yaw), 0.0])
                if abs(math.sin(yaw - az)) > math.sin(math.radians(10.0)):
                    continue
                x = x - (x @ a) * a
                res = solve_ik(p, pitch, x / np.linalg.norm(x), model, q_near_rad)
                if res.ok:
                    results.append(res)
            if results:
                break
    if not results:
        return IKResult(False, None, reason)
    if q_near_rad is not None:
        qn = np.asarray(q_near_rad, float)
        return min(results, key=lambda s: float(np.sum((s.q_rad - qn) ** 2)))
    return min(results, key=lambda s: (s.elbow != "up", abs(float(s.q_rad[4]))))
