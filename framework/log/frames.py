"""The log's frame names: the robot's are its URDF link names.

Foxglove's 3D panel places a link's geometry (and an image, a scan) by the
``/tf`` frame of the same name, so the log names the robot's frames as its
description's ``frames:`` say (:class:`~reparto.framework.robot.RobotFrames`,
links of the robot's URDF), and a URDF loaded next to the log lines up with
it. The true robot is the base link; the estimated base is a frame of its
own (the base's name and ``_est``), so the two are told apart. Nothing here
names a robot's link: a second robot's log names its own.
"""

from __future__ import annotations

from ..robot import RobotFrames, sole_robot

__all__ = ["WORLD", "EST_PREFIX", "RobotFrames", "robot_frames", "parcel"]

WORLD = "world"
"""The map frame (z up, origin of the scene's coordinates)."""

EST_PREFIX = "est/"
"""The estimated robot's ghost: the model's links drawn again in frames of this prefix."""


def robot_frames(frames: RobotFrames | None = None) -> RobotFrames:
    """``frames``, or where none are given (a log of a world that names no
    robot) the frames of the one shipped robot, as a scene that names no
    robot gets it; ValueError when there is no such robot."""
    if frames is not None:
        return frames
    robot = sole_robot()
    if robot is None or robot.frames is None:
        raise ValueError("no robot frames given and no single shipped robot with frames to take them from")
    return robot.frames


def parcel(parcel_id) -> str:
    """The frame of parcel ``parcel_id`` (child of ``world``)."""
    return f"parcel_{parcel_id}"
