"""Arm kinematics: DH forward kinematics and the geometric inverse.

The arm is the robot's, as its description declares it (``World.robot()``);
the thesis' form of the same table (frame 0 upside down) is derived from it,
so the solver is tested on both conventions without a copy of the numbers."""

import math
from dataclasses import replace

import numpy as np
import pytest
from reparto.framework.sim.youbot import robot_info
from reparto.skills.lib import arm_kinematics as ak

ZUP = ak.arm_model_from_robot_info(robot_info())
"""The simulated robot's arm: Table 1 written for a z-up frame 0."""
THESIS = replace(
    ZUP,
    dh=(
        replace(ZUP.dh[0], a_m=-ZUP.dh[0].a_m),
        replace(ZUP.dh[1], theta_offset_rad=-ZUP.dh[1].theta_offset_rad),
        *ZUP.dh[2:],
    ),
)
"""The thesis' Table 1 (``a1 = -0.033``, ``theta2 = q2 + pi/2``): the same arm, frame 0 upside down."""


def test_dh_transform_is_rigid():
    T = ak.dh_transform(0.3, 0.1, -0.2, 1.1)
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)


def test_zero_pose_matches_the_table():
    # q = 0 with Table 1: the chain points along -z of the arm base,
    # 0.147 - 0.155 - 0.135 - 0.218 below it, offset -0.033 along x.
    T = ak.forward_kinematics(np.zeros(5), THESIS)
    assert np.allclose(T[:3, 3], [-0.033, 0.0, 0.147 - 0.155 - 0.135 - 0.218], atol=1e-12)
    assert np.allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)


@pytest.mark.parametrize("model", [THESIS, ZUP], ids=["thesis", "zup"])
def test_fk_of_ik_recovers_thousands_of_poses(model):
    rng = np.random.default_rng(42)
    worst = 0.0
    for _ in range(3000):
        q = rng.uniform(model.lower_rad, model.upper_rad)
        T = ak.forward_kinematics(q, model)
        res = ak.ik_pose(T, model, q_near_rad=q)
        assert res.ok, res.reason
        assert np.all(np.isfinite(res.q_rad))
        assert ak.within_limits(res.q_rad, model)
        T2 = ak.forward_kinematics(res.q_rad, model)
        worst = max(worst, np.linalg.norm(T2[:3, 3] - T[:3, 3]), np.abs(T2[:3, :3] - T[:3, :3]).max())
    assert worst < 1e-6


def test_position_pitch_ik_round_trip_both_elbows():
    rng = np.random.default_rng(7)
    model = THESIS.with_limits(np.full(5, -math.pi), np.full(5, math.pi))
    seen = set()
    n = 0
    while n < 2000:
        q = rng.uniform(-math.pi, math.pi, 5)
        T = ak.forward_kinematics(q, model)
        p, z = T[:3, 3], T[:3, 2]
        if math.hypot(p[0], p[1]) < 1e-3:
            continue
        radial = np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
        pitch = math.atan2(z[2], float(z @ radial))
        sols, reason = ak.solve_ik_all(p, pitch, T[:3, 0], model)
        assert sols, reason
        for s in sols:
            Ts = ak.forward_kinematics(s.q_rad, model)
            assert np.linalg.norm(Ts[:3, 3] - p) < 1e-6
            assert np.allclose(Ts[:3, 2], z, atol=1e-6)
            assert np.allclose(Ts[:3, 0], T[:3, 0], atol=1e-6)
            seen.add(s.elbow)
        n += 1
    assert seen == {"up", "down"}


def test_unreachable_is_reported_not_nan():
    far = ak.solve_ik([1.0, 0.0, 0.2], -math.pi / 2, None, THESIS)
    assert not far.ok and far.reason == "out_of_reach" and far.q_rad is None
    res = ak.top_down_grasp([0.0, 0.0, 3.0], 0.0, THESIS)
    assert not res.ok and res.reason == "out_of_reach"


def test_joint_limits_are_reported():
    tight = THESIS.with_limits(np.full(5, -0.01), np.full(5, 0.01))
    # Reachable geometrically (inside the workspace) but not within +-0.01 rad.
    res = ak.solve_ik([0.2, 0.1, 0.1], 0.0, None, tight)
    assert not res.ok and res.reason == "joint_limits"


def test_orientation_out_of_the_arm_plane_is_reported():
    T = np.eye(4)
    T[:3, 3] = [0.25, 0.0, 0.0]
    # Approach along +y: perpendicular to the vertical plane through the target.
    T[:3, :3] = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)
    res = ak.ik_pose(T, THESIS)
    assert not res.ok and res.reason == "orientation"


@pytest.mark.parametrize("yaw", [0.0, 0.4, -1.2, 2.5])
def test_top_down_grasp_points_down_with_yaw(yaw):
    model = THESIS.with_limits(np.full(5, -math.pi), np.full(5, math.pi))
    p = np.array([0.05, 0.22, -0.05])
    res = ak.top_down_grasp(p, yaw, model)
    assert res.ok, res.reason
    T = ak.forward_kinematics(res.q_rad, model)
    assert np.linalg.norm(T[:3, 3] - p) < 1e-9
    assert np.allclose(T[:3, 2], [0, 0, -1], atol=1e-9)
    # Parallel gripper: yaw is equivalent modulo pi.
    x_yaw = math.atan2(T[1, 0], T[0, 0])
    assert abs(math.remainder(x_yaw - yaw, math.pi)) < 1e-9


def test_ik_prefers_the_nearest_solution():
    model = THESIS.with_limits(np.full(5, -math.pi), np.full(5, math.pi))
    p = np.array([0.2, 0.0, 0.1])
    sols, _ = ak.solve_ik_all(p, 0.0, None, model)
    assert len(sols) >= 2
    for s in sols:
        picked = ak.solve_ik(p, 0.0, None, model, q_near_rad=s.q_rad + 0.01)
        assert np.allclose(picked.q_rad, s.q_rad)


def test_zup_table_is_the_thesis_arm_upside_down_frame0():
    # Same link lengths; q = 0 points straight up in the z-up form.
    T = ak.forward_kinematics(np.zeros(5), ZUP)
    assert np.allclose(T[:3, 3], [0.033, 0.0, 0.147 + 0.155 + 0.135 + 0.218], atol=1e-12)
    # Positive q2 bends forward (+x).
    assert ak.forward_kinematics([0, 0.3, 0, 0, 0], ZUP)[0, 3] > 0.033


def test_model_from_robot_info_reads_dh_and_limits():
    from types import SimpleNamespace

    rows = [[0.1, 0.2, 0.3, 0.4]] * 5
    info = SimpleNamespace(
        extras={"dh_theta_offset_d_a_alpha": rows}, arm_lower_rad=np.full(5, -1.0), arm_upper_rad=np.full(5, 1.0)
    )
    m = ak.arm_model_from_robot_info(info)
    assert m.dh == (ak.DHRow(0.1, 0.2, 0.3, 0.4),) * 5 and np.all(m.lower_rad == -1.0)
    with pytest.raises(ValueError, match="declares no arm DH table"):
        ak.arm_model_from_robot_info(SimpleNamespace(extras={}, arm_lower_rad=(), arm_upper_rad=()))
