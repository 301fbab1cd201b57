"""The log's frame names: the robot's are its URDF link names.

Foxglove's 3D panel places a link's geometry (and an image, a scan) by the
``/tf`` frame of the same name, so the log names frames as the robot's URDF
(scenes/robots/youbot/youbot.urdf) names its links, and a URDF loaded next to
the log lines up with it. The true robot is ``base_link``; the estimated
base is a frame of its own, ``base_link_est``, so the two are told apart.
"""

WORLD = "world"
"""The map frame (z up, origin of the scene's coordinates)."""
BASE = "base_link"
"""The robot's base where it truly is (where it is estimated when there is no truth)."""
BASE_EST = "base_link_est"
"""The base where the robot believes it is (the port of kind ``pose_estimate``)."""
LASER = "laser_link"
"""The laser's frame, child of ``base_link``; scans are in it."""
ARM_BASE = "arm_base"
"""The arm's base link (DH frame 0), child of ``base_link``."""
CAMERA = "wrist_camera_optical"
"""The wrist camera's optical frame (x right, y down, z forward), child of
``arm_base``; images and the camera calibration are in it. (The URDF's
``wrist_camera_link`` is the camera body, x forward.)"""


def parcel(parcel_id) -> str:
    """The frame of parcel ``parcel_id`` (child of ``world``)."""
    return f"parcel_{parcel_id}"
