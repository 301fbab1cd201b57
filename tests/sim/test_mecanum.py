"""Mecanum kinematics: inverse/forward round trip and the thesis' structure."""

import math

import numpy as np
import pytest
from reparto.framework.sim.mecanum import (
    MecanumGeometry,
    integrate_pose,
    twist_from_wheel_speeds,
    wheel_angles_after,
    wheel_speeds_from_twist,
)
from reparto.framework.world import BodyTwist, Pose2D

GEOM = MecanumGeometry()


@pytest.mark.parametrize(
    "twist", [BodyTwist(0.3, 0, 0), BodyTwist(0, -0.2, 0), BodyTwist(0, 0, 1.1), BodyTwist(0.4, 0.25, -0.7)]
)
def test_round_trip(twist):
    w = wheel_speeds_from_twist(twist, GEOM)
    back = twist_from_wheel_speeds(w, GEOM)
    assert (back.vx, back.vy, back.wz) == pytest.approx((twist.vx, twist.vy, twist.wz), abs=1e-12)


def test_forward_is_left_inverse_of_inverse():
    np.testing.assert_allclose(GEOM.forward_matrix() @ GEOM.inverse_matrix(), np.eye(3), atol=1e-12)


def test_pure_motions_have_the_expected_wheel_pattern():
    r = GEOM.wheel_radius_m
    np.testing.assert_allclose(wheel_speeds_from_twist(BodyTwist(r, 0, 0), GEOM), [1, 1, 1, 1])
    # strafe left: FL and RR backwards, FR and RL forwards
    np.testing.assert_allclose(wheel_speeds_from_twist(BodyTwist(0, r, 0), GEOM), [-1, 1, 1, -1])
    # turn left (counter-clockwise): left wheels backwards, right wheels forwards
    k = GEOM.k_m
    np.testing.assert_allclose(wheel_speeds_from_twist(BodyTwist(0, 0, r / k), GEOM), [-1, 1, -1, 1])


def test_integrate_pose_straight_and_turning():
    p = integrate_pose(Pose2D(1.0, 2.0, math.pi / 2), 0.5, 0.0, 0.0)
    assert (p.x, p.y, p.yaw) == pytest.approx((1.0, 2.5, math.pi / 2))
    # a full circle of radius 1 in small steps comes back to the start
    p = Pose2D(0.0, 0.0, 0.0)
    n = 2000
    for _ in range(n):
        p = integrate_pose(p, 2 * math.pi / n, 0.0, 2 * math.pi / n)
    assert (p.x, p.y) == pytest.approx((0.0, 0.0), abs=1e-5)


@pytest.mark.parametrize("substeps", [0, 1, 10, 37])
def test_wheel_angles_after_rounds_as_the_substeps_in_place_adds(substeps):
    rng = np.random.default_rng(substeps)
    for _ in range(50):
        angles, turn = rng.normal(0.0, 200.0, 4), rng.normal(0.0, 0.1, 4) * rng.choice([1e-9, 1.0, 1e3], 4)
        expected = angles.copy()
        for _ in range(substeps):
            expected += turn
        got = wheel_angles_after(angles, turn, substeps)
        assert got.dtype == np.float64 and got.tobytes() == expected.tobytes()
