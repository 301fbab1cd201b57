"""The ground-truth grading of the navigation benchmark: the footprint's
clearance to the scene's boxes (the collision-free figure rests on it)."""

import importlib.util
import math
from pathlib import Path

import numpy as np
from reparto.framework.world import Pose2D

_path = Path(__file__).resolve().parents[2] / "bench" / "navigation.py"
_spec = importlib.util.spec_from_file_location("bench_navigation_grading", _path)
nav = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(nav)


def box(cx, cy, sx, sy, yaw=0.0):
    return nav.footprint_corners(Pose2D(cx, cy, yaw), (sx, sy))


def test_clearance_of_separated_touching_and_overlapping_rectangles():
    base = nav.footprint_corners(Pose2D(0.0, 0.0, 0.0), (0.58, 0.38))
    boxes = np.array([box(1.0, 0.0, 0.2, 2.0)])  # a wall 0.9 m ahead of the centre: 0.61 m from the front face
    assert math.isclose(nav.rectangle_clearance_m(base, boxes), 0.9 - 0.29, abs_tol=1e-9)
    # corner to corner, diagonally
    corner = np.array([box(0.29 + 0.3 + 0.1, 0.19 + 0.4 + 0.1, 0.2, 0.2)])
    assert math.isclose(nav.rectangle_clearance_m(base, corner), 0.5, abs_tol=1e-9)
    assert nav.rectangle_clearance_m(base, np.array([box(0.3, 0.0, 0.1, 0.1)])) == 0.0  # overlaps the front face
    assert nav.rectangle_clearance_m(base, np.array([box(0.0, 0.0, 2.0, 2.0)])) == 0.0  # base inside a box
    # a yawed box whose corner reaches past the face without a vertex of either inside the other's edges
    diamond = np.array([box(0.29 + 0.1, 0.0, 0.2, 0.2, math.pi / 4)])
    assert nav.rectangle_clearance_m(base, diamond) == 0.0
    # the least over several
    assert math.isclose(nav.rectangle_clearance_m(base, np.concatenate([boxes, corner])), 0.5, abs_tol=1e-9)


def test_rotated_footprint_clearance():
    base = nav.footprint_corners(Pose2D(0.0, 0.0, math.pi / 2), (0.58, 0.38))  # now 0.38 wide along x
    wall = np.array([box(0.19 + 0.05 + 0.1, 0.0, 0.2, 3.0)])
    assert math.isclose(nav.rectangle_clearance_m(base, wall), 0.05, abs_tol=1e-9)
