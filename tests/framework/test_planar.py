"""Planar footprint geometry: rectangles, overlap, containment."""

import math

import numpy as np
import pytest
from reparto.framework.planar import convex_overlap, point_in_rect, rect_corners


def test_corners_are_counter_clockwise_about_the_centre():
    c = rect_corners((1.0, 2.0), (2.0, 1.0), 0.0)
    assert np.allclose(c, [(0.0, 1.5), (2.0, 1.5), (2.0, 2.5), (0.0, 2.5)])
    r = rect_corners((0.0, 0.0), (2.0, 1.0), math.pi / 2)
    assert np.allclose(r, [(0.5, -1.0), (0.5, 1.0), (-0.5, 1.0), (-0.5, -1.0)])


@pytest.mark.parametrize(
    "center, yaw, overlap",
    [
        ((0.99, 0.0), 0.0, True),  # 1 cm into the other
        ((1.0, 0.0), 0.0, False),  # touching edges do not overlap
        ((1.2, 0.0), math.pi / 4, True),  # a corner (0.707 m from its centre) reaches x = 0.49
        ((1.25, 0.0), math.pi / 4, False),
        ((0.0, 0.0), 0.3, True),  # same centre
    ],
)
def test_overlap_by_separating_axes(center, yaw, overlap):
    unit = rect_corners((0.0, 0.0), (1.0, 1.0), 0.0)
    assert convex_overlap(unit, rect_corners(center, (1.0, 1.0), yaw)) is overlap
    assert convex_overlap(rect_corners(center, (1.0, 1.0), yaw), unit) is overlap


def test_point_in_a_rotated_rectangle():
    assert point_in_rect((0.0, 0.9), (0.0, 0.0), (2.0, 0.2), math.pi / 2)
    assert not point_in_rect((0.9, 0.0), (0.0, 0.0), (2.0, 0.2), math.pi / 2)
