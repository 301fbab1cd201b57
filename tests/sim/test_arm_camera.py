"""Arm, gripper and wrist camera: a physical grasp-and-lift by commanding
joints directly, and ArUco detection of a parcel in a camera frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from reparto.framework.sim import make_backend
from reparto.framework.sim import youbot as yb
from reparto.framework.world import BodyTwist
from world_grading import ik_tool_down

pytestmark = pytest.mark.world


@pytest.fixture(scope="module")
def at_table_a(office):
    b = make_backend(office, seed=7, start="table_A")
    yield b
    b.close()


def parcel_in_armbase(b, pid=7):
    T_world_armbase = b.truth.robot_pose().matrix() @ b.world.robot().T_base_armbase
    P = b.truth.object_poses()[f"parcel_{pid}"]
    return np.linalg.inv(T_world_armbase) @ P, T_world_armbase


def settle(b, q, steps=30):
    b.world.set_arm_targets(q)
    for _ in range(steps):
        b.step(0.05)


def test_camera_sees_the_parcel_and_aruco_reads_its_id(at_table_a, office):
    b = at_table_a
    P_a, _ = parcel_in_armbase(b)
    q, _ = ik_tool_down(P_a[:3, 3] + [0.0, 0.0, 0.06])
    settle(b, q, 40)
    frame = b.world.capture_frame()
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.K[0, 0] > 0 and frame.K[0, 2] == pytest.approx(320)
    np.testing.assert_allclose(frame.T_armbase_camera, yb.T_armbase_camera(b.world.joint_states().positions[:5]))
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), cv2.aruco.DetectorParameters()
    )
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY))
    assert ids is not None and 7 in ids.ravel()
    # the marker's pose from the image, through T_armbase_camera, lands on a face of the parcel
    L = office.marker_length_m
    obj = np.array([[-L / 2, L / 2, 0], [L / 2, L / 2, 0], [L / 2, -L / 2, 0], [-L / 2, -L / 2, 0]], np.float32)
    k = list(ids.ravel()).index(7)
    ok, _, tvec = cv2.solvePnP(obj, corners[k][0], frame.K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    assert ok
    est = (frame.T_armbase_camera @ np.append(tvec.ravel(), 1.0))[:3]
    h = office.parcel_size_m / 2
    faces = [
        P_a[:3, 3] + P_a[:3, :3] @ (h * np.array(n)) for n in [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)]
    ]
    assert min(np.linalg.norm(est - f) for f in faces) < 0.006
    assert b.telemetry().new_frames and b.telemetry().new_frames == []  # handed over once


def test_grasp_and_lift_holds_the_parcel_by_friction(office):
    b = make_backend(office, seed=8, start="table_A")
    w = b.world
    P_a, T_world_armbase = parcel_in_armbase(b)
    z0 = b.truth.object_poses()["parcel_7"][2, 3]
    w.set_gripper_width(yb.GRIPPER_MAX_WIDTH_M)
    q_pre, _ = ik_tool_down(P_a[:3, 3] + [0.0, 0.0, 0.05])
    settle(b, q_pre, 40)
    q_grasp, res = ik_tool_down(P_a[:3, 3], q_pre)
    assert res < 1e-6  # the parcel is reachable with the gripper pointing down
    settle(b, q_grasp, 30)
    w.set_gripper_width(0.0)
    for _ in range(20):
        b.step(0.05)
    width = w.joint_states().gripper_width_m
    assert width == pytest.approx(office.parcel_size_m, abs=2e-3)  # stopped by the box, not closed
    q_lift, _ = ik_tool_down(P_a[:3, 3] + [0.0, 0.0, 0.05], q_grasp)
    settle(b, q_lift, 40)
    P = b.truth.object_poses()["parcel_7"]
    assert P[2, 3] - z0 > 0.03  # lifted well off the table (the tool-down reach tops out here)
    # carry it while the base turns and drives
    w.set_base_twist(BodyTwist(0.3, 0.0, 0.6))
    for _ in range(40):
        b.step(0.05)
    w.set_base_twist(BodyTwist())
    for _ in range(10):
        b.step(0.05)
    tcp = b.truth.link_poses()["gripper_tcp"]
    P = b.truth.object_poses()["parcel_7"]
    assert np.linalg.norm(P[:3, 3] - tcp[:3, 3]) < 0.01
    # open: it falls
    w.set_gripper_width(yb.GRIPPER_MAX_WIDTH_M)
    for _ in range(30):
        b.step(0.05)
    assert b.truth.object_poses()["parcel_7"][2, 3] < P[2, 3] - 0.03


def test_platform_and_table_tops_are_reachable_tool_down(office):
    info = yb.robot_info()
    T_ab = np.linalg.inv(info.T_base_armbase)
    on_platform = (T_ab @ info.T_base_platform)[:3, 3] + [0.0, 0.0, office.parcel_size_m / 2]
    seeds = [(0.0, -0.8, -0.8, -1.5, 0.0), (0.0, 0.5, 1.0, 1.5, 0.0)]
    assert min(ik_tool_down(on_platform, s)[1] for s in seeds) < 1e-6
    for table in office.tables.values():
        T_world_armbase = table.approach.matrix() @ info.T_base_armbase
        c = np.array([*table.place_center_xy_m, table.height_m + office.parcel_size_m / 2, 1.0])
        p = (np.linalg.inv(T_world_armbase) @ c)[:3]
        assert ik_tool_down(p)[1] < 1e-6, table.name


def test_look_pose_sees_the_top_marker_from_the_approach_pose(office):
    b = make_backend(office, seed=9, start="table_A")
    settle(b, np.array(b.world.robot().extras["camera_look_pose_rad"]), 40)
    frame = b.world.capture_frame()
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), cv2.aruco.DetectorParameters()
    )
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY))
    assert ids is not None and 7 in ids.ravel()
    assert frame.T_armbase_camera[2, 2] < -0.75  # looking forward-down, within 40 deg of vertical
    assert max(np.ptp(c[0][:, 0]) for c in corners) > 60  # pixels: big enough to estimate a pose
