"""Every channel as documented: decoded by the mcap library from the schema in the file."""

from __future__ import annotations

import json
import math

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from reparto.framework.log import foxglove as fx
from reparto.framework.log.schemas import BY_TOPIC, CHANNELS


@pytest.fixture(scope="module")
def decoded(mission_log):
    path, _, _ = mission_log
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        channels = {c.topic: (c, summary.schemas[c.schema_id]) for c in summary.channels.values()}
        for _schema, channel, message in reader.iter_messages():
            if channel.message_encoding == "json":
                out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
        f.seek(0)
        for _schema, channel, message, obj in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages(topics=[c.topic for c in CHANNELS if c.encoding == "protobuf"]):
            out.setdefault(channel.topic, []).append((message.log_time, obj))
    return channels, out, summary


def test_every_documented_channel_is_in_the_file_with_its_schema(decoded):
    channels, out, summary = decoded
    assert set(channels) == {c.topic for c in CHANNELS}
    for topic, (ch, schema) in channels.items():
        doc = BY_TOPIC[topic]
        assert ch.message_encoding == doc.encoding
        assert schema.name == doc.schema
        assert schema.encoding == ("jsonschema" if doc.encoding == "json" else "protobuf")
        assert out.get(topic), f"no messages on {topic}"
    assert summary.statistics.chunk_count > 1
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)


def test_json_channels_validate_against_their_schema(decoded):
    channels, out, _ = decoded
    for topic in ("/tree/structure", "/tree/ticks", "/blackboard", "/blackboard/snapshot", "/robot/pose_error"):
        schema = json.loads(channels[topic][1].data)
        validator = jsonschema.Draft202012Validator(schema)
        for _ns, body in out[topic]:
            validator.validate(body)
    bad = {"tick": 1, "t_s": 0.0, "root_status": "MAYBE", "nodes": []}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, json.loads(channels["/tree/ticks"][1].data))


def test_log_time_is_sim_time(decoded):
    _, out, _ = decoded
    for ns, body in out["/tree/ticks"][:50]:
        assert ns == round(body["t_s"] * 1e9)


def test_foxglove_messages_carry_the_world(decoded, mission_log):
    _, out, _ = decoded
    _, grid = out["/map"][0]
    cells, res, origin = fx.grid_cells(grid)
    assert cells.shape == (160, 200) and res == 0.05 and grid.frame_id == "world"
    assert (cells[0] == fx.MAP_OCCUPIED).all() and (cells == fx.MAP_FREE).any()

    tf_ns, tf = out["/tf"][-1]
    assert {"base_link", "base_link_est"} <= {t.child_frame_id for t in tf.transforms}
    # arm links and parcels are written when they move, and every frame at least once a second
    for second in range(int(tf_ns * 1e-9)):
        window = [m for ns, m in out["/tf"] if second <= ns * 1e-9 < second + 1.0 + 1e-6]
        frames = {t.child_frame_id: t.parent_frame_id for m in window for t in m.transforms}
        assert {"base_link", "base_link_est", "laser_link", "parcel_0", "parcel_2", "arm_base"} <= set(frames), second
        assert frames["arm_base"] == "base_link" and frames["parcel_0"] == "world"
    for _, m in out["/tf"]:
        for t in m.transforms:
            q = t.rotation
            assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-9)
    # at most 10 Hz
    times = np.array([ns for ns, m in out["/tf"] if "base_link" in {t.child_frame_id for t in m.transforms}]) * 1e-9
    assert np.diff(times).min() >= 0.1 - 1e-6

    scans = out["/scan"]
    assert len(scans[0][1].ranges) == 240 and scans[0][1].frame_id == "laser_link"
    assert len({s.timestamp.ToNanoseconds() for _, s in scans}) == len(scans)  # only new stamps

    particles = out["/particles"]
    assert all(len(p.poses) == 200 for _, p in particles)
    pt = np.array([ns for ns, _ in particles]) * 1e-9
    assert len(pt) >= 2 and np.diff(pt).min() >= 0.5 - 1e-6  # at most 2 Hz

    route = out["/route"][0][1]
    assert len(route.poses) == 30 and route.frame_id == "world"
    assert out["/robot/pose"][0][1].frame_id == "world"
    js = out["/joint_states"][0][1]
    assert [j.name for j in js.joints][-1] == "gripper"

    img = out["/camera/wrist"][0][1]
    assert img.format == "jpeg" and img.data[:2] == b"\xff\xd8" and img.frame_id == "wrist_camera_optical"
    cal = out["/camera/wrist/calibration"][0][1]
    assert (cal.width, cal.height, cal.frame_id) == (640, 480, "wrist_camera_optical")
    assert list(cal.K) == [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0] and len(cal.P) == 12
    assert len(out["/camera/wrist/calibration"]) == len(out["/camera/wrist"])
    assert out["/log"][0][1].name.startswith("plan_route")


def test_matrix_quaternion_matches_scipy():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    for R in Rotation.random(50, random_state=1).as_matrix():
        x, y, z, w = fx.matrix_quaternion(R)
        q = Rotation.from_matrix(R).as_quat()
        q = q if q[3] >= 0 else -q
        assert np.allclose([x, y, z, w], q, atol=1e-9)
    del rng


def test_pose_round_trips_through_pose_in_frame():
    from reparto.framework.world import Pose2D

    p = Pose2D(1.5, -2.0, 2.9)
    q = fx.pose_from_msg(fx.pose_in_frame(3.0, p))
    assert math.isclose(q.x, p.x) and math.isclose(q.y, p.y) and math.isclose(q.yaw, p.yaw, abs_tol=1e-12)


def test_map_is_drawn_in_map_grey(decoded):
    """Foxglove draws a Grid exactly (no colour map) when it has uint8
    red/green/blue/alpha fields: free white, obstacle black, unknown grey."""
    _, out, _ = decoded
    _, grid = out["/map"][0]
    assert [(f.name, f.offset, f.type) for f in grid.fields][:4] == [
        (c, i, fx.PackedElementField.UINT8) for i, c in enumerate(("red", "green", "blue", "alpha"))
    ]
    raw = np.frombuffer(grid.data, np.uint8).reshape(-1, grid.row_stride)
    rgba = raw.reshape(raw.shape[0], grid.column_count, grid.cell_stride)[..., :4]
    cells, _, _ = fx.grid_cells(grid)
    assert (rgba[cells == fx.MAP_OCCUPIED][:, :3] == 0).all() and (rgba[cells == fx.MAP_FREE][:, :3] == 254).all()
    assert (rgba[..., 3] == 255).all()


def test_every_schema_is_foxglove_well_known_or_documented_reparto_json(decoded):
    from pathlib import Path

    import foxglove_schemas_protobuf as well_known
    from reparto.framework.log.schemas import JSON_SCHEMAS, schema_bytes

    known = {p.stem.removesuffix("_pb2") for p in Path(well_known.__file__).parent.glob("*_pb2.py")}
    channels, _, _ = decoded
    for topic, (_ch, schema) in channels.items():
        if schema.encoding == "protobuf":
            package, _, name = schema.name.partition(".")
            assert package == "foxglove" and name in known, (topic, schema.name)
        else:
            assert schema.encoding == "jsonschema" and schema.name in JSON_SCHEMAS, (topic, schema.name)
            assert schema.data == schema_bytes(schema.name)


def test_every_frame_an_image_scan_pose_or_entity_names_has_a_transform(decoded):
    """Each frame a message is in reaches ``world`` through /tf, so Foxglove
    can place it in the 3D panel (the robot drawn from its URDF included)."""
    _, out, _ = decoded
    parent = {t.child_frame_id: t.parent_frame_id for _, m in out["/tf"] for t in m.transforms}

    def reaches_world(frame: str) -> bool:
        seen = set()
        while frame != "world":
            if frame in seen or frame not in parent:
                return False
            seen.add(frame)
            frame = parent[frame]
        return True

    named = set()
    for topic in (
        "/camera/wrist",
        "/camera/wrist/calibration",
        "/scan",
        "/robot/pose",
        "/robot/pose_true",
        "/particles",
        "/route",
        "/map",
    ):
        named |= {m.frame_id for _, m in out[topic]}
    for topic in ("/scene", "/robot/model", "/map/obstacles"):
        named |= {e.frame_id for _, m in out[topic] for e in m.entities}
    missing = sorted(f for f in named if not reaches_world(f))
    assert not missing, missing
    assert {"wrist_camera_optical", "laser_link", "parcel_0", "arm_link_5", "wheel_fl_link", "est/base_link"} <= named


def test_the_3d_scene_shows_the_site_robot_parcels_and_events(decoded):
    from _scripted_delivery import delivery_scene

    _, out, _ = decoded
    scene = delivery_scene(1)
    first = {e.id: e for _, m in out["/scene"] if _ == 0 for e in m.entities}
    assert {"walls/wall_s", "furniture/cabinet", "tables/table_A", "unmapped/box_0", "parcels/0"} <= set(first)
    assert first["parcels/0"].frame_locked and first["parcels/0"].frame_id == "parcel_0"
    top = first["tables/table_A"].cubes[0]
    assert math.isclose(top.pose.position.z + top.size.z / 2, scene.tables["table_A"].height_m)
    later = [(ns, e.id) for ns, m in out["/scene"] if ns > 0 for e in m.entities]
    assert (5_000_000_000, "unmapped/event_obstacle_0") in later  # the obstacle appears when it does
    assert any(ns == 8_000_000_000 and i.startswith("events/kidnap") for ns, i in later)
    model = {e.id: e for _, m in out["/robot/model"] for e in m.entities}
    assert {"robot/base_link", "robot/arm_link_3", "robot/wrist_camera_link", "robot_est/base_link"} <= set(model)
    assert model["robot/base_link"].frame_id == "base_link" and model["robot_est/base_link"].frame_id == "est/base_link"
    assert all(e.frame_locked for e in model.values())
    obstacles = [m for _, m in out["/map/obstacles"] if m.entities]
    assert obstacles and len(obstacles[0].entities[0].cubes) == 8  # the 8 points the mission recorded


def test_the_shipped_foxglove_layout_names_only_channels_of_the_log():
    """docs/foxglove/reparto-layout.json: every panel in the layout is
    configured, and every topic a panel shows is a channel the log has."""
    from pathlib import Path

    layout = json.loads((Path(__file__).resolve().parents[2] / "docs" / "foxglove" / "reparto-layout.json").read_text())

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    panels = leaves(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])
    assert {p.split("!")[0] for p in panels} >= {"3D", "Image", "RosOut", "Plot", "RawMessages"}
    topics = {c.topic for c in CHANNELS}
    named = set()
    for config in layout["configById"].values():
        named |= set(config.get("topics", {}))
        named |= {config[k] for k in ("topicPath",) if k in config}
        named |= {v for k, v in config.get("imageMode", {}).items() if k.endswith("Topic")}
        named |= {p["value"].split(".")[0] for p in config.get("paths", [])}
        named |= {v["cameraInfoTopic"] for v in config.get("topics", {}).values() if "cameraInfoTopic" in v}
    assert named and named <= topics, sorted(named - topics)
    assert {"/map", "/scene", "/robot/model", "/camera/wrist", "/robot/pose_error", "/tree/ticks"} <= named
