"""align_with_aruco, pick and place in the SAPIEN office: the skills' arm
model against the URDF, the marker pose from a rendered frame, and the
whole fetch-and-deliver of parcel 7 from table_A to table_C. Graded with
ground truth inside the tests only."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest
from reparto.framework.mission import parse_mission
from reparto.framework.runner import Runner
from reparto.framework.sim import SimBackend, make_backend
from reparto.framework.sim import youbot as yb
from reparto.framework.testing import make_skill
from reparto.framework.world import Pose2D
from reparto.skills.lib import arm_kinematics as ak
from reparto.skills.lib.fiducials import MarkerDetector
from scipy.optimize import least_squares

pytestmark = pytest.mark.world


def test_skills_arm_model_matches_the_urdf(office):
    """FK of the model the skills build from RobotInfo == the simulated
    gripper_tcp link, at measured joint angles while the arm moves."""
    b = make_backend(office, seed=11, start="home")
    model = ak.arm_model_from_robot_info(b.world.robot())
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(6):
        b.world.set_arm_targets(rng.uniform(model.lower_rad * 0.6, model.upper_rad * 0.6))
        for _ in range(8):
            b.step(0.05)
        q = b.world.joint_states().positions[:5]
        T_world_armbase = b.truth.robot_pose().matrix() @ b.world.robot().T_base_armbase
        T_true = b.truth.link_poses()["gripper_tcp"]
        T_model = T_world_armbase @ ak.forward_kinematics(q, model)
        worst = max(worst, float(np.linalg.norm(T_true[:3, 3] - T_model[:3, 3])))
        np.testing.assert_allclose(T_true[:3, :3], T_model[:3, :3], atol=1e-4)
    assert worst < 1e-4
    b.close()


def _camera_q_looking_at(p_armbase, distance_m, pitch_rad):
    """Arm angles (q1 towards the point, q5 = 0) putting the wrist camera
    ``distance_m`` from ``p_armbase``, looking at it ``pitch_rad`` below
    the horizontal. Numerical, a grading aid."""
    az = math.atan2(p_armbase[1], p_armbase[0])
    axis = np.array([math.cos(pitch_rad) * math.cos(az), math.cos(pitch_rad) * math.sin(az), -math.sin(pitch_rad)])
    eye = np.asarray(p_armbase) - distance_m * axis

    def res(q4):
        q = np.array([az, *q4, 0.0])
        T = yb.T_armbase_camera(q)
        return np.concatenate([T[:3, 3] - eye, 0.2 * (T[:3, 2] - axis)])

    sol = least_squares(res, [0.0, 0.8, 1.2], bounds=(yb.ARM_LOWER_RAD[1:4], yb.ARM_UPPER_RAD[1:4]))
    return np.array([az, *sol.x, 0.0]), float(np.abs(sol.fun).max())


@pytest.mark.parametrize("camera_size", [(640, 480)])
def test_marker_pose_from_a_rendered_frame_within_5mm_at_30cm(office, camera_size):
    b = make_backend(
        office,
        seed=12,
        start=office.site_info().tables["table_A"].approach.compose(Pose2D(-0.12, 0.0, 0.0)),
        camera_size=camera_size,
    )
    T_world_armbase = b.truth.robot_pose().matrix() @ b.world.robot().T_base_armbase
    P = b.truth.object_poses()["parcel_7"]
    h = office.parcel_size_m / 2
    # Every face but the bottom wears marker 7: (centre, outward normal) in the world.
    faces = [
        (P[:3, 3] + h * (P[:3, :3] @ n), P[:3, :3] @ n)
        for n in np.array([(0, 0, 1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)], float)
    ]
    p_a = (np.linalg.inv(T_world_armbase) @ np.append(faces[0][0], 1.0))[:3]
    q, residual = _camera_q_looking_at(p_a, 0.30, math.radians(30))  # q4 limits steeper views
    assert residual < 2e-3
    b.world.set_arm_targets(q)
    for _ in range(40):
        b.step(0.05)
    frame = b.world.capture_frame()
    det = MarkerDetector().find(frame.rgb, 7, frame.K, office.marker_length_m)
    assert det is not None and det.T_camera_marker is not None
    T_est = T_world_armbase @ frame.T_armbase_camera @ det.T_camera_marker
    centre, normal = min(faces, key=lambda f: np.linalg.norm(T_est[:3, 3] - f[0]))
    distance = float(
        np.linalg.norm(T_world_armbase[:3, :3] @ frame.T_armbase_camera[:3, 3] + T_world_armbase[:3, 3] - centre)
    )
    assert distance == pytest.approx(0.30, abs=0.03)
    assert np.linalg.norm(T_est[:3, 3] - centre) < 0.005
    assert float(T_est[:3, 2] @ normal) > math.cos(math.radians(5))  # and it is that face's marker
    b.close()


MISSION = """
mission: fetch_7_to_table_C
tree:
  sequence:
    children:
      - localize_global: {mode: local, initial_pose: table_A, initial_std_m: 0.1, initial_std_yaw_rad: 0.2}
      - retry:
          attempts: 3
          child:
            sequence:
              children:
                - align_with_aruco: {marker_id: 7}
                - pick: {marker_id: 7}
      - plan_route: {goal: table_C}
      - follow_path: {}
      - place: {target: table_C}
"""


class ParcelWatch:
    """Backend wrapper: the true parcel pose (and the robot's) after every
    step, for grading; the skills see only ``world``."""

    def __init__(self, backend):
        self.backend, self.world, self.truth = backend, backend.world, backend.truth
        self.track: list[tuple[Pose2D, np.ndarray]] = []

    def step(self, dt_s: float) -> None:
        self.backend.step(dt_s)
        self.track.append((self.truth.robot_pose(), self.truth.object_poses()["parcel_7"]))

    def telemetry(self):
        return self.backend.telemetry()

    def close(self) -> None:
        self.backend.close()


def test_align_pick_drive_and_place_parcel_7_on_table_C(office):
    site = office.site_info()
    start = site.tables["table_A"].approach.compose(Pose2D(-0.10, 0.08, math.radians(7)))
    watch = ParcelWatch(SimBackend(office, seed=21, start=start))
    P0 = watch.truth.object_poses()["parcel_7"].copy()
    py_trees.blackboard.Blackboard.clear()
    outcome = Runner(parse_mission(MISSION), backend=watch, seed=21, time_limit_s=240.0).run()
    assert outcome.status == "SUCCESS", outcome.reason
    # Carried on the rear platform while driving: somewhere far from both tables, the
    # parcel sat on the platform top, level.
    T_base_platform = yb.robot_info().T_base_platform
    on_platform = 0
    for robot, P in watch.track:
        far = all(math.hypot(robot.x - t.approach.x, robot.y - t.approach.y) > 1.0 for t in site.tables.values())
        if far:
            rel = np.linalg.inv(robot.matrix()) @ P
            assert abs(rel[2, 3] - (T_base_platform[2, 3] + office.parcel_size_m / 2)) < 0.004
            assert np.all(np.abs(rel[:2, 3] - T_base_platform[:2, 3]) < np.array(yb.PLATFORM_SIZE_XY_M) / 2)
            on_platform += 1
    assert on_platform > 100
    # Placed in table_C's region, resting level on the top.
    table = site.tables["table_C"]
    P = watch.track[-1][1]
    err = np.abs(P[:2, 3] - np.asarray(table.place_center_xy_m))
    assert np.all(err <= np.asarray(table.place_size_xy_m) / 2), P[:3, 3]
    assert float(np.linalg.norm(P[:2, 3] - table.place_center_xy_m)) < 0.03
    assert P[2, 3] == pytest.approx(table.top_height_m + office.parcel_size_m / 2, abs=0.003)
    assert P[2, 2] > math.cos(math.radians(5))
    assert np.linalg.norm(P[:2, 3] - P0[:2, 3]) > 4.0  # it really travelled


def _tick(backend, skill, max_s=120.0):
    """Tick one skill at 20 Hz against the backend until it finishes."""
    for _ in range(int(max_s / 0.05)):
        skill.tick_once()
        if skill.status != py_trees.common.Status.RUNNING:
            break
        backend.step(0.05)
    return skill.status


def test_pick_reports_grasp_failed_when_the_parcel_is_gone(office):
    """Fault injection (the test moves the parcel off the table inside the
    simulator after alignment): the fingers close on nothing and pick says
    grasp_failed from the finger gap alone."""
    import sapien
    from reparto.skills.align_with_aruco import AlignWithAruco
    from reparto.skills.pick import Pick

    py_trees.blackboard.Blackboard.clear()
    b = SimBackend(
        office, seed=31, start=office.site_info().tables["table_A"].approach.compose(Pose2D(-0.05, -0.04, 0.05))
    )
    align = make_skill(AlignWithAruco, b.world, node_name="align", marker_id=7)
    assert _tick(b, align) == py_trees.common.Status.SUCCESS, align.feedback_message
    b._parcels["parcel_7"].set_pose(sapien.Pose([1.2, 0.3, 0.02]))  # on the floor, out of reach
    pick = make_skill(Pick, b.world, marker_id=7)
    assert _tick(b, pick) == py_trees.common.Status.FAILURE
    assert pick.failure_reason == "grasp_failed", pick.feedback_message
    assert pick.bb_get("carrying") is None
    b.close()
