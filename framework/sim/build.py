"""Turn a :class:`~reparto.framework.scene.Scene` into SAPIEN actors.

Static geometry (walls, furniture, tables, obstacles) becomes static actors;
parcels are light dynamic boxes wearing the UV-mapped marker cube mesh.
"""

from __future__ import annotations

import math

import numpy as np
import sapien

from ..scene import Box, Parcel, Scene
from . import markers

PARCEL_FRICTION = 1.0
"""Static and dynamic friction of parcels (cardboard on rubber pads)."""


def yaw_quat(yaw_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation about z."""
    return np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])


def add_floor(scene: sapien.Scene, size_xy_m) -> None:
    """An infinite collision plane at z = 0 and a visible floor slab under the site."""
    scene.add_ground(0.0, render=False)
    b = scene.create_actor_builder()
    hx, hy = size_xy_m[0] / 2 + 0.5, size_xy_m[1] / 2 + 0.5
    b.add_box_visual(
        half_size=[hx, hy, 0.005],
        material=sapien.render.RenderMaterial(base_color=[0.78, 0.78, 0.76, 1.0], roughness=0.9),
    )
    b.set_initial_pose(sapien.Pose([size_xy_m[0] / 2, size_xy_m[1] / 2, -0.005]))
    b.build_static(name="floor_visual")


def add_box(scene: sapien.Scene, box: Box) -> sapien.Entity:
    """A static box actor (name = the box's name)."""
    b = scene.create_actor_builder()
    half = [s / 2 for s in box.size_xyz_m]
    b.add_box_collision(half_size=half)
    b.add_box_visual(half_size=half, material=sapien.render.RenderMaterial(base_color=[*box.color, 1.0], roughness=0.8))
    b.set_initial_pose(
        sapien.Pose([box.center_xy_m[0], box.center_xy_m[1], box.base_z_m + half[2]], yaw_quat(box.yaw_rad))
    )
    b.set_name(box.name)
    return b.build_static(name=box.name)


def add_parcel(scene: sapien.Scene, parcel: Parcel, marker_length_m: float) -> sapien.Entity:
    """A dynamic cube with the marker texture on all faces."""
    fill = marker_length_m / parcel.size_m
    markers.ensure_assets([parcel.id], fill)
    b = scene.create_actor_builder()
    h = parcel.size_m / 2
    mat = scene.create_physical_material(PARCEL_FRICTION, PARCEL_FRICTION, 0.0)
    volume = parcel.size_m**3
    b.add_box_collision(half_size=[h, h, h], material=mat, density=parcel.mass_kg / volume)
    rmat = sapien.render.RenderMaterial(base_color=[1, 1, 1, 1], roughness=0.9)
    rmat.base_color_texture = sapien.render.RenderTexture2D(str(markers.texture_path(parcel.id, fill)))
    b.add_visual_from_file(str(markers.CUBE_OBJ), scale=[parcel.size_m] * 3, material=rmat)
    b.set_initial_pose(sapien.Pose(list(parcel.center_xyz_m), yaw_quat(parcel.yaw_rad)))
    name = f"parcel_{parcel.id}"
    b.set_name(name)
    return b.build(name=name)


def add_lights(scene: sapien.Scene, size_xy_m) -> None:
    scene.set_ambient_light([0.45, 0.45, 0.45])
    scene.add_directional_light([0.3, 0.4, -1.0], [0.7, 0.7, 0.7], shadow=False)
    cx, cy = size_xy_m[0] / 2, size_xy_m[1] / 2
    scene.add_point_light([cx, cy, 2.5], [1.5, 1.5, 1.5])


def build_static(scene: sapien.Scene, model: Scene) -> dict[str, sapien.Entity]:
    """Floor, lights and every static box; returns obstacle entities by name."""
    add_floor(scene, model.floor_size_xy_m)
    add_lights(scene, model.floor_size_xy_m)
    for box in model.static_boxes():
        add_box(scene, box)
    return {box.name: add_box(scene, box) for box in model.obstacles}
