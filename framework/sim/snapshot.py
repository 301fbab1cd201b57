"""Pictures of a scene with the robot in it, for users and docs.

``top`` is an orthographic plan view of the whole floor; ``perspective`` a
view from above the south-west corner. Rendering runs on the CPU through
Mesa's lavapipe when there is no GPU (the first frame compiles shaders: a
few seconds).
"""

from __future__ import annotations

import math

import numpy as np

VIEWS = ("top", "perspective")


def _look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_camera in SAPIEN's camera convention (x forward, y left, z up)."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    left = np.cross(up, fwd)
    if np.linalg.norm(left) < 1e-9:
        left = np.cross((0.0, 1.0, 0.0), fwd)
    left /= np.linalg.norm(left)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = fwd, left, np.cross(fwd, left), eye
    return T


def snapshot(backend, view: str = "top", size: tuple[int, int] = (1280, 960)) -> np.ndarray:
    """Render the backend's scene as an RGB uint8 image."""
    import sapien

    if view not in VIEWS:
        raise ValueError(f"view must be one of {VIEWS}")
    scene = backend._scene
    fx, fy = backend.model.floor_size_xy_m
    w, h = size
    cam = scene.add_camera(f"snapshot_{view}", w, h, math.radians(45), 0.05, 60.0)
    if view == "top":
        T = _look_at((fx / 2, fy / 2, 20.0), (fx / 2, fy / 2, 0.0), up=(0.0, 1.0, 0.0))
        half_h = max(fy / 2, fx / 2 * h / w) + 0.3
        half_w = half_h * w / h
        cam.set_orthographic_parameters(0.05, 60.0, -half_w, half_w, -half_h, half_h)
    else:
        T = _look_at((-0.35 * fx, -0.55 * fy, 0.9 * max(fx, fy)), (fx / 2, fy * 0.45, 0.0))
    cam.entity.set_pose(sapien.Pose(T.astype(np.float32)))
    scene.update_render()
    cam.take_picture()
    rgba = cam.get_picture("Color")
    scene.remove_entity(cam.entity)
    return (np.clip(rgba[..., :3], 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
