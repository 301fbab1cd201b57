"""The robot description: the robot's own geometry, as data the scene names.

A scene says which robot works in it (``robot: NAME``, a folder of the
shipped ``scenes/robots/`` holding ``robot.yaml`` and the URDF). The
framework's core reads from it only what the site format needs: the
footprint (a pose the scene names must leave room for the base), the front
offset (a table's approach pose stands the bumper ``approach_gap`` off its
edge) and the laser's height (the map holds what cuts the beam plane). The
backend that simulates the robot (framework/sim/) reads the rest (the arm's
DH table, its look, search and stow poses) from the same file, and hands
what skills may know to them through ``World.robot()``: one place for each
number. The log names the robot's frames as the description's ``frames:``
say (:class:`RobotFrames`): links of the robot's URDF, which is where the
link names come from (a name that is no link of it is an error here).

A second robot is a second folder: ``robot.yaml`` and its URDF
(docs/robot.md, "Adding a robot").
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import yaml

from .resources import scenes_dir


@dataclass(frozen=True)
class RobotFrames:
    """The robot's frames as the log names them (Foxglove places a URDF
    link's geometry, a scan, an image by the ``/tf`` frame of that name)."""

    base: str
    """The base link (the base frame: on the floor under the base centre, x forward, z up)."""
    laser: str
    """The laser's link, child of the base; scans are in it."""
    armbase: str
    """The arm's base link (DH frame 0), child of the base."""
    camera: str
    """The wrist camera's optical frame (x right, y down, z forward), child of
    ``armbase`` in the log; images and the calibration are in it. Not
    necessarily a URDF link (the youBot's URDF has the camera body)."""

    @property
    def base_est(self) -> str:
        """The frame of the base where the robot believes it is: the base's name and ``_est``."""
        return self.base + "_est"


URDF_FRAMES = ("base", "laser", "armbase")
"""The :class:`RobotFrames` that must be links of the robot's URDF."""


@dataclass(frozen=True)
class RobotDescription:
    """A robot's geometry (metres, radians; the base frame: x forward, z up)."""

    name: str
    urdf: Path
    footprint_xy_m: tuple[float, float]
    """Base length x width, centred on the base frame."""
    front_m: float
    """Base centre to the front bumper."""
    laser_xyz_m: tuple[float, float, float]
    """The laser in the base frame; its z is the height of the beam plane."""
    arm_dh: tuple[tuple[float, float, float, float], ...] = ()
    """Standard DH rows ``(theta offset rad, d m, a m, alpha rad)``, ``theta_i = q_i + offset``."""
    look_pose_rad: tuple[float, ...] = ()
    """An arm pose whose wrist camera looks down at a table's place region from its approach pose."""
    search_poses_rad: tuple[tuple[float, ...], ...] = ()
    """More arm poses a marker search looks from besides the look pose (nearer, farther)."""
    stow_pose_rad: tuple[float, ...] = ()
    """The arm's travel posture: folded over the base, nothing beyond the footprint."""
    carry_point_m: tuple[float, ...] = ()
    """Where the tool carries a load while the arm turns: (distance from the
    arm axis, height above the arm base), compact and clear of the platform."""
    max_grasp_tilt_rad: float | None = None
    """How far a grasp may tilt from vertical to reach farther or higher."""
    frames: RobotFrames | None = None
    """The log's names of the robot's frames (``frames:``); None if the description names none."""
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def laser_height_m(self) -> float:
        return self.laser_xyz_m[2]


def robots_dir() -> Path:
    """The shipped robot descriptions (one folder each)."""
    return scenes_dir() / "robots"


def urdf_links(urdf: Path) -> list[str]:
    """The link names of a URDF file, in its order."""
    return [str(e.get("name")) for e in ET.parse(urdf).getroot().iter("link")]


def _pose(values) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def _frames(raw: dict | None, urdf: Path, where: Path) -> RobotFrames | None:
    """The description's ``frames:``; ValueError naming ``where`` for a
    missing entry or a name that is no link of ``urdf``."""
    if raw is None:
        return None
    missing = [k for k in (*URDF_FRAMES, "camera") if k not in raw]
    if missing:
        raise ValueError(f"{where}: frames: missing {', '.join(missing)}")
    links = set(urdf_links(urdf))
    for key in URDF_FRAMES:
        if raw[key] not in links:
            raise ValueError(f"{where}: frames.{key}: {raw[key]!r} is not a link of {urdf.name}")
    return RobotFrames(**{k: str(raw[k]) for k in (*URDF_FRAMES, "camera")})


def read_robot(path: Path) -> RobotDescription:
    """The robot description in ``path`` (a ``robot.yaml``; its URDF
    beside it, as its ``urdf:`` names it); ValueError if it does not hold."""
    raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    arm = raw.get("arm") or {}
    dh = tuple((math.radians(th), float(d), float(a), math.radians(al)) for th, d, a, al in arm.get("dh", ()))
    urdf = path.parent / str(raw["urdf"])
    return RobotDescription(
        name=str(raw["robot"]),
        urdf=urdf,
        footprint_xy_m=(float(raw["footprint_xy_m"][0]), float(raw["footprint_xy_m"][1])),
        front_m=float(raw["front_m"]),
        laser_xyz_m=tuple(float(v) for v in raw["laser_xyz_m"]),  # type: ignore[arg-type]
        arm_dh=dh,
        look_pose_rad=_pose(arm.get("look_pose_rad", ())),
        search_poses_rad=tuple(_pose(q) for q in arm.get("search_poses_rad", ())),
        stow_pose_rad=_pose(arm.get("stow_pose_rad", ())),
        carry_point_m=_pose(arm.get("carry_point_m", ())),
        max_grasp_tilt_rad=float(arm["max_grasp_tilt_rad"]) if "max_grasp_tilt_rad" in arm else None,
        frames=_frames(raw.get("frames"), urdf, path),
    )


@cache
def load_robot(name: str) -> RobotDescription:
    """The shipped robot ``name`` (``robots_dir()/name/robot.yaml``); KeyError if none."""
    path = robots_dir() / name / "robot.yaml"
    if not path.is_file():
        raise KeyError(name)
    return read_robot(path)


def shipped_robots() -> list[str]:
    return sorted(p.parent.name for p in robots_dir().glob("*/robot.yaml"))


def sole_robot() -> RobotDescription | None:
    """The shipped robot when exactly one is shipped (what a scene that names
    no robot gets), else None."""
    known = shipped_robots()
    return load_robot(known[0]) if len(known) == 1 else None
