"""Navigation in the SAPIEN office: localize from a random start, plan to
table_D, drive there; graded against ground truth inside the test."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import py_trees
import pytest
from reparto.framework.mission import parse_mission
from reparto.framework.runner import Runner
from reparto.framework.world import wrap_angle

MISSION = """
mission: go_to_table_D
tree:
  sequence:
    children:
      - localize_global: {particles: 2000, particles_global: 20000, timeout_s: 60}
      - plan_route: {goal: table_D}
      - follow_path: {timeout_s: 90}
"""


class CollisionWatch:
    """Backend wrapper: records ground-truth contact and estimate error after every step."""

    def __init__(self, backend):
        self.backend, self.world, self.truth = backend, backend.world, backend.truth
        self.collided = False
        self.track_err: list[float] = []
        self.track_err_t: list[float] = []
        self.lost_at_s: list[float] = []
        self._was_localized = False

    def step(self, dt_s: float) -> None:
        self.backend.step(dt_s)
        self.collided |= bool(self.truth.in_collision())
        est = py_trees.blackboard.Blackboard.storage.get("/robot_pose_est")
        localized = bool(py_trees.blackboard.Blackboard.storage.get("/localized"))
        if self._was_localized and not localized:
            self.lost_at_s.append(self.world.time_s())
        self._was_localized = localized
        if est is not None and localized:
            t = self.truth.robot_pose()
            self.track_err.append(math.hypot(est.x - t.x, est.y - t.y))
            self.track_err_t.append(self.world.time_s())

    def telemetry(self):
        return self.backend.telemetry()

    def close(self) -> None:
        self.final_pose = self.truth.robot_pose()  # the runner closes the backend at the end
        self.backend.close()


@pytest.mark.world
@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 3, 5])
def test_localize_and_drive_to_table_D(office, seed):
    from reparto.framework.sim.backend import SimBackend

    watch = CollisionWatch(SimBackend(office, seed=seed, start="random"))
    start = watch.truth.robot_pose()
    outcome = Runner(parse_mission(MISSION), backend=watch, seed=seed, time_limit_s=200.0).run()
    assert outcome.status == "SUCCESS", outcome.reason
    goal = office.site_info().tables["table_D"].approach
    truth = watch.final_pose
    assert math.hypot(truth.x - goal.x, truth.y - goal.y) < 0.05, (start, truth)
    assert abs(wrap_angle(truth.yaw - goal.yaw)) < math.radians(3)
    assert not watch.collided
    assert watch.track_err and float(np.max(watch.track_err)) < 0.10


REPO = Path(__file__).resolve().parents[2]


def run_shipped(mission_file: str, seed: int):
    """Run a shipped mission through the real Runner on its SAPIEN scene,
    watched by ground truth; returns (outcome, watch, scene)."""
    from reparto.framework.launch import prepare

    run = prepare(REPO / "missions" / mission_file, seed=seed)
    watch = CollisionWatch(run.make_backend(warm_renderer=False))
    outcome = run.run(backend=watch, time_limit_s=150.0)
    return outcome, watch, run.scene, run.mission


def assert_arrived(watch, scene, goal_name: str):
    goal = scene.site_info().tables[goal_name].approach
    truth = watch.final_pose
    assert math.hypot(truth.x - goal.x, truth.y - goal.y) < 0.05, truth
    assert abs(wrap_angle(truth.yaw - goal.yaw)) < math.radians(3), truth
    assert not watch.collided, "the base touched the scene"


@pytest.mark.world
def test_blocked_corridor_replans_around_the_crate():
    outcome, watch, scene, mission = run_shipped("navigate_blocked.yaml", seed=0)
    assert outcome.status == "SUCCESS", (outcome.reason, outcome.failure_chain)
    assert_arrived(watch, scene, mission.blackboard["goal"])
    # follow_path stopped at the crate and recorded it: the points lie on the crate's faces
    pts = np.asarray(py_trees.blackboard.Blackboard.storage["/map_obstacles"])
    crate = next(o for o in scene.obstacles if o.name == "crate")
    (cx, cy), (sx, sy) = crate.center_xy_m, crate.size_xyz_m[:2]
    assert len(pts) >= 3
    assert np.all((np.abs(pts[:, 0] - cx) < sx / 2 + 0.05) & (np.abs(pts[:, 1] - cy) < sy / 2 + 0.05))
    assert watch.track_err and float(np.max(watch.track_err)) < 0.10


@pytest.mark.world
def test_kidnapped_robot_notices_relocalizes_and_arrives():
    outcome, watch, scene, mission = run_shipped("navigate_kidnapped.yaml", seed=0)
    assert outcome.status == "SUCCESS", (outcome.reason, outcome.failure_chain)
    kidnap = next(e for e in scene.events if e.kind == "kidnap")
    # the estimator noticed within a second of being carried away (and not before)
    assert watch.lost_at_s and kidnap.at_s <= watch.lost_at_s[0] < kidnap.at_s + 1.0, watch.lost_at_s
    assert_arrived(watch, scene, mission.blackboard["goal"])
    # tracking was good before the kidnap and after the re-localization (in
    # between, until the estimator notices, the estimate is wrong by metres)
    t, err = np.array(watch.track_err_t), np.array(watch.track_err)
    outside = (t < kidnap.at_s) | (t > watch.lost_at_s[0])
    assert (t > watch.lost_at_s[0]).any() and float(err[outside].max()) < 0.10
