"""Pure pieces of the batch: footprint clearance, Wilson intervals, summary and tables."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reparto.framework.batch.grade import (
    bounding_circles,
    could_be_nearer,
    polygon_clearances_m,
    rectangle_corners,
)
from reparto.framework.batch.results import summarize, wilson_interval, write_table
from reparto.framework.world import Pose2D


def square(cx, cy, side=1.0, yaw=0.0):
    return rectangle_corners(Pose2D(cx, cy, yaw), (side, side))


def test_clearance_between_separated_overlapping_and_rotated_boxes():
    robot = square(0, 0)
    others = np.stack([square(3, 0), square(0.9, 0), square(0, 2.5, yaw=math.pi / 4), square(2, 2)])
    d = polygon_clearances_m(robot, others)
    assert d[0] == pytest.approx(2.0)  # face to face
    assert d[1] == 0.0  # overlapping by 0.1 m
    assert d[2] == pytest.approx(2.5 - 0.5 - math.sqrt(0.5))  # a diamond's corner towards the face
    assert d[3] == pytest.approx(math.hypot(1, 1))  # corner to corner
    assert polygon_clearances_m(robot, np.zeros((0, 4, 2))).shape == (0,)


def test_clearance_zero_when_one_box_holds_the_other():
    assert polygon_clearances_m(square(0, 0, 0.2), square(0, 0, 5.0)[None])[0] == 0.0


def test_rectangle_corners_follow_the_pose():
    c = rectangle_corners(Pose2D(1.0, 2.0, math.pi / 2), (0.6, 0.4))
    # length 0.6 now along y: the corners span x 1 +- 0.2, y 2 +- 0.3
    assert np.allclose(sorted(set(np.round(c[:, 0], 9))), [0.8, 1.2])
    assert np.allclose(sorted(set(np.round(c[:, 1], 9))), [1.7, 2.3])


def test_pruned_running_minimum_equals_the_exact_one_along_a_path():
    """The grader computes exact clearances only for boxes whose bounding
    circle could be nearer than the running minimum; along a random walk
    through random boxes, the running minimum and the contact flag are the
    same as computing every box at every step."""
    rng = np.random.default_rng(3)
    boxes = np.stack(
        [
            rectangle_corners(Pose2D(*rng.uniform(0, 10, 2), rng.uniform(-3, 3)), tuple(rng.uniform(0.1, 2, 2)))
            for _ in range(40)
        ]
    )
    centres, radii = bounding_circles(boxes)
    footprint = (0.58, 0.38)
    radius = math.hypot(*footprint) / 2
    exact = pruned = math.inf
    pruned_counts = []
    xy = np.array([5.0, 5.0])
    for _ in range(400):
        xy = np.clip(xy + rng.normal(0, 0.15, 2), 0, 10)
        pose = Pose2D(float(xy[0]), float(xy[1]), float(rng.uniform(-3, 3)))
        base = rectangle_corners(pose, footprint)
        exact = min(exact, float(polygon_clearances_m(base, boxes).min()))
        near = could_be_nearer(xy, radius, centres, radii, pruned)
        pruned_counts.append(int(near.sum()))
        if near.any():
            pruned = min(pruned, float(polygon_clearances_m(base, boxes[near]).min()))
        assert pruned == exact
    assert exact == 0.0  # the walk hit boxes: contact is found too
    assert np.mean(pruned_counts) < 0.5 * len(boxes)  # and most boxes were skipped


def test_bounding_circles_hold_their_polygons():
    boxes = np.stack([square(1, 2, 2.0), square(-3, 0, 1.0, yaw=0.3)])
    centres, radii = bounding_circles(boxes)
    assert np.allclose(centres, [[1, 2], [-3, 0]])
    assert np.allclose(radii, [math.sqrt(2), math.sqrt(0.5)])
    assert bounding_circles(np.zeros((0, 4, 2)))[0].shape == (0, 2)


@pytest.mark.parametrize("k, n", [(0, 10), (10, 10), (5, 10), (190, 200), (1, 3)])
def test_wilson_interval_matches_scipy(k, n):
    from scipy.stats import binomtest

    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(ref.low, abs=1e-9) and b == pytest.approx(ref.high, abs=1e-9)


def test_wilson_interval_known_value_and_empty():
    assert wilson_interval(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)  # the textbook 0/10 upper bound
    assert wilson_interval(0, 0) == (0.0, 1.0)


def _row(i, variant, success, status="SUCCESS", leaf="", reason="", failed="", t=60.0):
    return {
        "run_id": f"r{i}",
        "key": f"k{i}",
        "variant": variant,
        "success": success,
        "status": status,
        "leaf": leaf,
        "leaf_reason": reason,
        "reason": reason,
        "failed": failed,
        "sim_time_s": t,
        "seed": i,
    }


def test_summary_groups_variants_and_failure_causes():
    rows = [
        _row(0, "a", True),
        _row(1, "a", False, "FAILURE", "pick", "grasp_missed"),
        _row(2, "b", False, "FAILURE", "pick", "grasp_missed"),
        _row(3, "b", False, "SUCCESS", failed="contact"),
        _row(4, "b", False, "CRASHED", reason="the worker died"),
        _row(5, "b", True, t=80.0),
    ]
    s = summarize(rows, "x", planned=8)
    assert s["overall"]["runs"] == 6 and s["overall"]["successes"] == 2
    assert s["overall"]["wilson95"] == [round(v, 4) for v in wilson_interval(2, 6)]
    assert s["variants"]["a"]["successes"] == 1 and s["variants"]["b"]["runs"] == 4
    causes = {(c["node"], c["reason"]): c for c in s["failure_causes"]}
    assert causes[("pick", "grasp_missed")]["count"] == 2 and causes[("pick", "grasp_missed")]["examples"] == [
        "r1",
        "r2",
    ]
    assert ("grade", "contact") in causes and ("CRASHED", "the worker died") in causes
    assert s["failure_causes"][0]["count"] == 2  # most frequent first
    assert s["mission_time_s_successes"]["p50"] == 70.0
    assert s["statuses"] == {"CRASHED": 1, "FAILURE": 2, "SUCCESS": 3}


def test_table_round_trips_through_parquet_and_csv(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    rows = [
        _row(0, "a", True) | {"min_clearance_m": 0.2, "delivered": True},
        _row(1, "a", False, "ERROR") | {"min_clearance_m": None, "delivered": None},
    ]
    write_table(rows, tmp_path)
    table = pq.read_table(tmp_path / "runs.parquet").to_pylist()
    assert [r["run_id"] for r in table] == ["r0", "r1"]
    assert table[0]["min_clearance_m"] == 0.2 and table[1]["delivered"] is None
    lines = (tmp_path / "runs.csv").read_text().splitlines()
    assert len(lines) == 3 and lines[0].startswith("run_id,mission,scene,seed")
