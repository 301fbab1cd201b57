"""Navigation in the SAPIEN office: localize from a random start, plan to
table_D, drive there; graded against ground truth inside the test."""

from __future__ import annotations

import math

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

    def step(self, dt_s: float) -> None:
        self.backend.step(dt_s)
        self.collided |= bool(self.truth.in_collision())
        est = py_trees.blackboard.Blackboard.storage.get("/robot_pose_est")
        if est is not None and py_trees.blackboard.Blackboard.storage.get("/localized"):
            t = self.truth.robot_pose()
            self.track_err.append(math.hypot(est.x - t.x, est.y - t.y))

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
