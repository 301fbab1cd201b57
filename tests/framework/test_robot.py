"""A robot is a folder (robot.yaml and its URDF), not code: a second, made-up
robot (tests/framework/robots/rover) loads through framework/robot.py, and a
log recorded with it names its frames, none of the youBot's. No SAPIEN."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from reparto.framework.log import LogReader
from reparto.framework.log.recorder import McapRecorder
from reparto.framework.robot import RobotFrames, load_robot, read_robot, urdf_links
from reparto.framework.ticks import NodeInfo, NodeTick, Telemetry, TickRecord
from reparto.framework.view.logsource import LogSource
from reparto.framework.world import CameraFrame, LaserScan, Pose2D

ROVER = Path(__file__).parent / "robots" / "rover" / "robot.yaml"


def test_a_second_robot_loads_from_its_folder():
    rover = read_robot(ROVER)
    assert rover.name == "rover" and rover.urdf == ROVER.parent / "rover.urdf"
    assert rover.footprint_xy_m == (0.40, 0.30) and rover.front_m == 0.20 and rover.laser_height_m == 0.12
    assert rover.frames == RobotFrames(base="chassis", laser="lidar", armbase="arm_root", camera="cam_optical")
    assert rover.frames.base_est == "chassis_est"
    assert len(rover.arm_dh) == 5 and rover.arm_dh[0] == (0.0, 0.10, 0.0, math.pi / 2)
    assert rover.look_pose_rad == (0.0, 0.3, 1.0, 1.2, 0.0)
    assert rover.search_poses_rad == ((0.0, 0.1, 0.9, 1.2, 0.0),) and rover.stow_pose_rad == (0.0, 0.0, 2.0, 1.0, 0.0)
    assert rover.carry_point_m == (0.12, 0.08) and rover.max_grasp_tilt_rad == 0.4
    assert urdf_links(rover.urdf) == ["chassis", "lidar", "wheel_left", "arm_root"]


def test_the_youbots_frames_are_its_urdf_links_but_the_optical_frame():
    youbot = load_robot("youbot")
    links = urdf_links(youbot.urdf)
    f = youbot.frames
    assert f is not None and {f.base, f.laser, f.armbase} <= set(links) and f.camera not in links


@pytest.mark.parametrize(
    "edit, message",
    [
        (("  laser: lidar\n", "  laser: lidar_link\n"), "frames.laser: 'lidar_link' is not a link of rover.urdf"),
        (("  camera: cam_optical\n", ""), "frames: missing camera"),
    ],
)
def test_a_frame_that_is_no_link_of_the_urdf_is_an_error(tmp_path, edit, message):
    folder = tmp_path / "rover"
    shutil.copytree(ROVER.parent, folder)
    text = (folder / "robot.yaml").read_text()
    assert edit[0] in text
    (folder / "robot.yaml").write_text(text.replace(*edit))
    with pytest.raises(ValueError) as err:
        read_robot(folder / "robot.yaml")
    assert str(err.value) == f"{folder / 'robot.yaml'}: {message}"


def _telemetry(t: float) -> Telemetry:
    scan = LaserScan(t, -1.0, 0.5, 0.02, 5.0, np.full(5, 2.0), Pose2D(0.15, 0.0, 0.0))
    frame = CameraFrame(t, np.zeros((4, 6, 3), np.uint8), np.eye(3), np.eye(4))
    return Telemetry(
        t,
        scan=scan,
        new_frames=[frame] if t == 0.0 else [],
        robot_pose_true=Pose2D(1.0 + t, 2.0, 0.0),
        link_poses_true={"arm_root": np.eye(4)},
    )


def test_a_log_of_the_second_robot_names_its_frames_and_none_of_the_youbots(tmp_path):
    rover = read_robot(ROVER)
    path = tmp_path / "rover.mcap"
    rec = McapRecorder(
        path, {"mission_name": "rover"}, threaded=False, robot_urdf=rover.urdf, robot_frames=rover.frames
    )
    rec.on_structure([NodeInfo(0, "wait", "skill", None, skill="wait")], 0.0)
    for i in range(3):
        rec.on_tick(TickRecord(i, i * 0.1, "RUNNING", (NodeTick(0, "RUNNING"),)), _telemetry(i * 0.1), {})
    rec.close({"status": "SUCCESS", "reason": ""})

    log = LogReader(str(path))
    edges = {(x.parent_frame_id, x.child_frame_id) for _t, msg in log.decoded("/tf") for x in msg.transforms}
    assert edges == {
        ("world", "chassis"),
        ("chassis", "lidar"),
        ("chassis", "arm_root"),  # from the telemetry, not the URDF's fixed mount
        ("chassis", "wheel_left"),  # from the URDF: nobody else places it
        ("chassis_est", "est/chassis"),
        ("arm_root", "cam_optical"),
    }
    assert {msg.frame_id for _t, msg in log.decoded("/scan")} == {"lidar"}
    assert {msg.frame_id for _t, msg in log.decoded("/camera/wrist")} == {"cam_optical"}
    assert {msg.frame_id for _t, msg in log.decoded("/camera/wrist/calibration")} == {"cam_optical"}
    youbot = load_robot("youbot").frames
    named = {f for edge in edges for f in edge}
    assert not named & {youbot.base, youbot.laser, youbot.armbase, youbot.camera, youbot.base_est}

    page = LogSource(str(path))  # the viewer finds the base by the ghost: the chassis' box is the footprint
    try:
        assert page.meta()["footprint"] == [[-0.2, -0.15], [0.2, -0.15], [0.2, 0.15], [-0.2, 0.15]]
    finally:
        page.close()
