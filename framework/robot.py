"""The robot description: the robot's own geometry, as data the scene names.

A scene says which robot works in it (``robot: NAME``, a folder of the
shipped ``scenes/robots/`` holding ``robot.yaml`` and the URDF). The
framework's core reads from it only what the site format needs: the
footprint (a pose the scene names must leave room for the base), the front
offset (a table's approach pose stands the bumper ``approach_gap`` off its
edge) and the laser's height (the map holds what cuts the beam plane). The
backend that simulates the robot (framework/sim/) reads the rest (the arm's
DH table, its look pose) from the same file, and hands what skills may know
to them through ``World.robot()``: one place for each number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import yaml

from .resources import scenes_dir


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
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def laser_height_m(self) -> float:
        return self.laser_xyz_m[2]


def robots_dir() -> Path:
    """The shipped robot descriptions (one folder each)."""
    return scenes_dir() / "robots"


@cache
def load_robot(name: str) -> RobotDescription:
    """The shipped robot ``name`` (``robots_dir()/name/robot.yaml``); KeyError if none."""
    path = robots_dir() / name / "robot.yaml"
    if not path.is_file():
        raise KeyError(name)
    raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    arm = raw.get("arm") or {}
    dh = tuple((math.radians(th), float(d), float(a), math.radians(al)) for th, d, a, al in arm.get("dh", ()))
    return RobotDescription(
        name=str(raw["robot"]),
        urdf=path.parent / str(raw["urdf"]),
        footprint_xy_m=(float(raw["footprint_xy_m"][0]), float(raw["footprint_xy_m"][1])),
        front_m=float(raw["front_m"]),
        laser_xyz_m=tuple(float(v) for v in raw["laser_xyz_m"]),  # type: ignore[arg-type]
        arm_dh=dh,
        look_pose_rad=tuple(float(v) for v in arm.get("look_pose_rad", ())),
    )


def shipped_robots() -> list[str]:
    return sorted(p.parent.name for p in robots_dir().glob("*/robot.yaml"))
