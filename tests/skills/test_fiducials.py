"""ArUco detection and marker pose on synthetic images of known geometry."""

import math

import numpy as np
import pytest
from reparto.skills.lib.fiducials import MarkerDetector, estimate_marker_pose, marker_object_points, render_marker_image
from scipy.spatial.transform import Rotation

K = np.array([[554.0, 0.0, 320.0], [0.0, 554.0, 240.0], [0.0, 0.0, 1.0]])
LENGTH_M = 0.04


def _pose(rng, distance_m=0.30):
    """A marker facing the camera (its z towards the lens) with some tilt."""
    T = np.eye(4)
    tilt = Rotation.from_euler("xyz", rng.uniform(-25, 25, 3), degrees=True)
    T[:3, :3] = (Rotation.from_euler("x", 180, degrees=True) * tilt).as_matrix()
    T[:3, 3] = [rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), distance_m]
    return T


def test_object_points_are_a_square_of_the_given_side():
    pts = marker_object_points(0.1)
    sides = np.linalg.norm(pts - np.roll(pts, -1, axis=0), axis=1)
    assert np.allclose(sides, 0.1)


def test_pose_from_exact_corners_is_exact():
    rng = np.random.default_rng(3)
    import cv2

    T = _pose(rng)
    rvec = cv2.Rodrigues(T[:3, :3])[0]
    img, _ = cv2.projectPoints(marker_object_points(LENGTH_M), rvec, T[:3, 3], K, np.zeros(5))
    est, err = estimate_marker_pose(img.reshape(4, 2), LENGTH_M, K)
    assert err < 1e-6
    assert np.allclose(est, T, atol=1e-6)


def test_detects_and_estimates_rendered_marker_within_5mm_at_30cm():
    rng = np.random.default_rng(11)
    det = MarkerDetector()
    for _ in range(20):
        T = _pose(rng)
        image = render_marker_image(7, LENGTH_M, T, K)
        found = det.find(image, 7, K, LENGTH_M)
        assert found is not None
        assert np.linalg.norm(found.T_camera_marker[:3, 3] - T[:3, 3]) < 0.005
        R_err = found.T_camera_marker[:3, :3].T @ T[:3, :3]
        angle = math.degrees(math.acos(min(1.0, (np.trace(R_err) - 1) / 2)))
        assert angle < 3.0


def test_other_ids_and_empty_images():
    rng = np.random.default_rng(5)
    det = MarkerDetector()
    image = render_marker_image(12, LENGTH_M, _pose(rng), K)
    assert det.find(image, 7, K, LENGTH_M) is None
    assert [d.marker_id for d in det.detect(image)] == [12]
    assert det.detect(np.full((480, 640, 3), 128, np.uint8)) == []


@pytest.mark.parametrize("marker_id", [0, 7, 12, 49])
def test_detects_each_dictionary_id(marker_id):
    rng = np.random.default_rng(marker_id)
    image = render_marker_image(marker_id, LENGTH_M, _pose(rng, 0.25), K)
    assert [d.marker_id for d in MarkerDetector().detect(image)] == [marker_id]
