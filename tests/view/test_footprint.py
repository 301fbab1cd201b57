"""The robot's footprint on the viewer's map comes from the robot's model
(the log's /robot/model, drawn from its URDF), not from a fixed box."""

from __future__ import annotations

import math

from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from reparto.framework.log import scene3d
from reparto.framework.log.recorder import McapRecorder
from reparto.framework.sim import youbot
from reparto.framework.sim.youbot import urdf_path
from reparto.framework.ticks import NodeInfo, NodeTick, TickRecord
from reparto.framework.view.live import LiveFeed, LiveSource
from reparto.framework.view.logsource import LogSource
from reparto.framework.view.model import footprint


def _box_model(frame: str, center_xy, size_xy, yaw: float) -> SceneUpdate:
    update = SceneUpdate()
    ent = update.entities.add(frame_id=frame)
    cube = ent.cubes.add()
    cube.pose.position.x, cube.pose.position.y = center_xy
    cube.pose.orientation.z, cube.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    cube.size.x, cube.size.y, cube.size.z = (*size_xy, 0.1)
    return update


def test_the_youbots_model_gives_its_datasheet_footprint():
    lx, ly = youbot.robot_info().footprint_xy_m
    corners = footprint([scene3d.urdf_entities(0.0, urdf_path())])
    assert corners == [[-lx / 2, -ly / 2], [lx / 2, -ly / 2], [lx / 2, ly / 2], [-lx / 2, ly / 2]]


def test_the_footprint_holds_every_box_of_the_base_turned_or_not_and_nothing_else():
    model = [
        _box_model("base_link", (0.1, 0.0), (0.4, 0.2), 0.0),
        _box_model("base_link", (-0.3, 0.0), (0.2, 0.2), math.pi / 2),  # turned: still 0.2 x 0.2
        _box_model("est/base_link", (5.0, 5.0), (3.0, 3.0), 0.0),  # the estimate's ghost is not the robot
        _box_model("arm_link_1", (0.0, 2.0), (0.1, 0.1), 0.0),
    ]
    assert footprint(model) == [[-0.4, -0.1], [0.3, -0.1], [0.3, 0.1], [-0.4, 0.1]]
    assert footprint(model[2:]) is None


def _log(path, robot_urdf):
    rec = McapRecorder(path, {"mission_name": "footprint"}, threaded=False, robot_urdf=robot_urdf)
    rec.on_structure([NodeInfo(0, "wait", "skill", None, skill="wait")], 0.0)
    for i in range(3):
        rec.on_tick(TickRecord(i, i * 0.05, "RUNNING", (NodeTick(0, "RUNNING"),)), None, {})
    rec.close({"status": "SUCCESS", "reason": ""})


def test_a_log_gives_the_page_its_robots_footprint_or_none(tmp_path):
    _log(tmp_path / "robot.mcap", urdf_path())
    _log(tmp_path / "no_robot.mcap", None)
    with_robot, without = LogSource(str(tmp_path / "robot.mcap")), LogSource(str(tmp_path / "no_robot.mcap"))
    try:
        assert with_robot.meta()["footprint"] == footprint([scene3d.urdf_entities(0.0, urdf_path())])
        assert without.meta()["footprint"] is None
    finally:
        with_robot.close()
        without.close()


def test_a_live_run_gives_the_page_the_same_footprint():
    feed = LiveFeed()
    feed.watch(None, urdf_path())
    assert LiveSource(feed).meta()["footprint"] == footprint([scene3d.urdf_entities(0.0, urdf_path())])
    feed.watch(None, None)
    assert LiveSource(feed).meta()["footprint"] is None
