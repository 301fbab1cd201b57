"""ArUco fiducials: detection (OpenCV's ``cv2.aruco.ArucoDetector``,
DICT_4X4_50 by default) and the marker's pose from its four corners and its
printed side length (``cv2.solvePnP``, IPPE_SQUARE).

Marker frame (OpenCV's convention for a square marker): origin at the
marker centre, ``x`` to the right and ``y`` up as the marker is printed, ``z``
out of the marker surface towards the viewer. The camera frame is OpenCV's
optical frame (``x`` right, ``y`` down, ``z`` forward). The result is
``T_camera_marker``, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["MarkerDetection", "MarkerDetector", "marker_object_points", "estimate_marker_pose", "render_marker_image"]


@dataclass(frozen=True)
class MarkerDetection:
    """One detected marker: its id, its corners in pixels (4x2, in the
    dictionary's order: top-left, top-right, bottom-right, bottom-left of the
    printed marker) and, when the pose was solved, ``T_camera_marker`` and
    the mean reprojection error in pixels."""

    marker_id: int
    corners_px: np.ndarray
    T_camera_marker: np.ndarray | None = None
    reprojection_px: float = float("nan")

    @property
    def side_px(self) -> float:
        """Mean side length in the image, pixels (how big the marker looks)."""
        c = self.corners_px
        return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


def marker_object_points(marker_length_m: float) -> np.ndarray:
    """The four corners in the marker frame, in the detector's order."""
    h = marker_length_m / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]], dtype=np.float64)


def estimate_marker_pose(corners_px: np.ndarray, marker_length_m: float, K: np.ndarray, dist=None):
    """``(T_camera_marker, reprojection_px)`` from one marker's corners, or
    ``(None, nan)`` when solvePnP fails."""
    obj = marker_object_points(marker_length_m)
    img = np.asarray(corners_px, dtype=np.float64).reshape(4, 2)
    dist = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, np.asarray(K, dtype=np.float64), dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        return None, float("nan")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, np.asarray(K, dtype=np.float64), dist, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, np.asarray(K, dtype=np.float64), dist)
    err = float(np.mean(np.linalg.norm(proj.reshape(4, 2) - img, axis=1)))
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    return T, err


class MarkerDetector:
    """Find markers of one dictionary in RGB or gray images and solve their
    poses. Construct once (the detector keeps its parameters) and call
    :meth:`detect` per frame."""

    def __init__(self, dictionary: int = cv2.aruco.DICT_4X4_50, subpixel: bool = True):
        params = cv2.aruco.DetectorParameters()
        if subpixel:
            # Sub-pixel corner refinement: the pose is only as good as the corners.
            params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(dictionary), params)

    def detect(
        self, image: np.ndarray, K: np.ndarray | None = None, marker_length_m: float | None = None
    ) -> list[MarkerDetection]:
        """All markers in ``image`` (HxWx3 RGB or HxW gray, uint8). With
        ``K`` and ``marker_length_m`` each comes with ``T_camera_marker``."""
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _ = self._detector.detectMarkers(gray)
        found: list[MarkerDetection] = []
        if ids is None:
            return found
        for c, i in zip(corners, ids.ravel()):
            c = c.reshape(4, 2).astype(np.float64)
            if K is not None and marker_length_m is not None:
                T, err = estimate_marker_pose(c, marker_length_m, K)
                found.append(MarkerDetection(int(i), c, T, err))
            else:
                found.append(MarkerDetection(int(i), c))
        return found

    def find(self, image, marker_id: int, K=None, marker_length_m=None) -> MarkerDetection | None:
        """The detection of ``marker_id`` (the largest if seen twice), or None."""
        hits = [d for d in self.detect(image, K, marker_length_m) if d.marker_id == marker_id]
        return max(hits, key=lambda d: d.side_px) if hits else None


def render_marker_image(
    marker_id: int,
    marker_length_m: float,
    T_camera_marker: np.ndarray,
    K: np.ndarray,
    size_wh: tuple[int, int] = (640, 480),
    dictionary: int = cv2.aruco.DICT_4X4_50,
    background: int = 200,
    border_bits: int = 1,
) -> np.ndarray:
    """A synthetic RGB camera image of one marker at a known pose, by
    projecting its corners (``cv2.projectPoints``) and warping the printed
    marker into them (``cv2.warpPerspective``). ``border_bits`` of white
    quiet zone are added around the black border, scaled so the black
    square keeps ``marker_length_m``. For tests and benchmarks."""
    cells = 4 + 2  # 4x4 bits + one black border cell each side
    px_per_cell = 40
    side = cells * px_per_cell
    marker = cv2.aruco.generateImageMarker(cv2.aruco.getPredefinedDictionary(dictionary), marker_id, side)
    q = border_bits * px_per_cell
    full = cv2.copyMakeBorder(marker, q, q, q, q, cv2.BORDER_CONSTANT, value=255)
    n = full.shape[0]
    # Quiet zone corners in the marker frame.
    half = marker_length_m / 2.0 * n / side
    obj = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0]])
    rvec = cv2.Rodrigues(np.asarray(T_camera_marker[:3, :3], dtype=np.float64))[0]
    tvec = np.asarray(T_camera_marker[:3, 3], dtype=np.float64)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, np.asarray(K, dtype=np.float64), np.zeros(5))
    src = np.array([[0, 0], [n, 0], [n, n], [0, n]], dtype=np.float32) - 0.5  # pixel edges, not centres
    H = cv2.getPerspectiveTransform(src, proj.reshape(4, 2).astype(np.float32))
    w, h = size_wh
    canvas = np.full((h, w), background, np.uint8)
    warped = cv2.warpPerspective(full, H, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    mask = cv2.warpPerspective(np.full_like(full, 255), H, (w, h), flags=cv2.INTER_NEAREST, borderValue=0)
    canvas[mask > 0] = warped[mask > 0]
    return cv2.cvtColor(canvas, cv2.COLOR_GRAY2RGB)
