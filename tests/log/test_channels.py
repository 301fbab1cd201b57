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
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding == "json":
                out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
        f.seek(0)
        for schema, channel, message, obj in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=[c.topic for c in CHANNELS if c.encoding == "protobuf"]):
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
    for topic in ("/tree/structure", "/tree/ticks", "/blackboard", "/blackboard/snapshot"):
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
    assert {"base", "base_true"} <= {t.child_frame_id for t in tf.transforms}
    # arm links and parcels are written when they move, and every frame at least once a second
    for second in range(int(tf_ns * 1e-9)):
        window = [m for ns, m in out["/tf"] if second <= ns * 1e-9 < second + 1.0 + 1e-6]
        frames = {t.child_frame_id: t.parent_frame_id for m in window for t in m.transforms}
        assert {"base", "base_true", "laser", "parcel_0", "parcel_2", "arm_link_0"} <= set(frames), second
        assert frames["arm_link_0"] == "base_true" and frames["parcel_0"] == "world"
    for _, m in out["/tf"]:
        for t in m.transforms:
            q = t.rotation
            assert math.isclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0, rel_tol=1e-9)
    # at most 10 Hz
    times = np.array([ns for ns, _ in out["/tf"]]) * 1e-9
    assert np.diff(times).min() >= 0.1 - 1e-6

    scans = out["/scan"]
    assert len(scans[0][1].ranges) == 240 and scans[0][1].frame_id == "laser"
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
    assert img.format == "jpeg" and img.data[:2] == b"\xff\xd8"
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
