"""The channels of a Reparto log: topic, encoding, schema and rate.

One table, :data:`CHANNELS`, is the single source of truth that the recorder
writes by, the reader reads by, the tests validate against and
docs/log-format.md describes. Reparto's own channels (tree, ticks,
blackboard) are JSON with a JSON Schema; the robot's world uses Foxglove's
well-known protobuf schemas so the file opens in Foxglove as it is.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

PROFILE = ""
"""MCAP header profile: none (Foxglove needs none for protobuf/JSON)."""

LIBRARY = "reparto-log/1"
"""Prefix of the MCAP header's library string; tells a Reparto log apart."""

FORMAT_VERSION = "1"

_STATUS = {"type": "string", "enum": ["INVALID", "RUNNING", "SUCCESS", "FAILURE"]}

TREE_STRUCTURE_SCHEMA = {
    "title": "reparto.TreeStructure",
    "description": "The built behaviour tree: every node with its parent and children.",
    "type": "object",
    "required": ["t_s", "nodes"],
    "additionalProperties": False,
    "properties": {
        "t_s": {"type": "number", "description": "sim time, seconds since mission start"},
        "nodes": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["id", "name", "kind", "parent", "children"],
                "additionalProperties": False,
                "properties": {
                    "id": {"type": "integer", "minimum": 0},
                    "name": {"type": "string"},
                    "kind": {"type": "string"},
                    "parent": {"type": ["integer", "null"]},
                    "children": {"type": "array", "items": {"type": "integer"}},
                    "skill": {"type": ["string", "null"]},
                    "params": {"type": "object"},
                    "source": {"type": "string"},
                    "ports": {
                        "type": "object",
                        "additionalProperties": {"type": "string"},
                        "description": "remapped ports of a skill: port name -> blackboard key",
                    },
                    "kinds": {
                        "type": "object",
                        "additionalProperties": {"type": "string"},
                        "description": "port kinds a skill writes: blackboard key -> kind (route, pose_estimate...)",
                    },
                },
            },
        },
    },
}

TREE_TICK_SCHEMA = {
    "title": "reparto.TreeTick",
    "description": "One tick: the visited nodes' status and feedback, in visiting order.",
    "type": "object",
    "required": ["tick", "t_s", "root_status", "nodes"],
    "additionalProperties": False,
    "properties": {
        "tick": {"type": "integer", "minimum": 0},
        "t_s": {"type": "number"},
        "root_status": _STATUS,
        "nodes": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["id", "status"],
                "additionalProperties": False,
                "properties": {
                    "id": {"type": "integer"},
                    "status": _STATUS,
                    "feedback": {"type": "string"},
                },
            },
        },
    },
}

BLACKBOARD_SCHEMA = {
    "title": "reparto.BlackboardWrites",
    "description": (
        "Blackboard keys written in one tick (or, on /blackboard/snapshot, the whole "
        "blackboard). Values are JSON; arrays, floats that are not finite and "
        "Reparto types are tagged objects (see docs/log-format.md)."
    ),
    "type": "object",
    "required": ["tick", "t_s", "values"],
    "additionalProperties": False,
    "properties": {
        "tick": {"type": "integer"},
        "t_s": {"type": "number"},
        "values": {"type": "object"},
    },
}


POSE_ERROR_SCHEMA = {
    "title": "reparto.PoseError",
    "description": "How far the estimated base pose is from the true one (ground truth, for evaluation).",
    "type": "object",
    "required": ["t_s", "position_m", "heading_rad"],
    "additionalProperties": False,
    "properties": {
        "t_s": {"type": "number", "description": "sim time, seconds since mission start"},
        "position_m": {"type": "number", "minimum": 0, "description": "distance between estimate and truth, m"},
        "heading_rad": {"type": "number", "minimum": 0, "description": "absolute heading error, rad (0..pi)"},
    },
}


SCENE_EVENT_SCHEMA = {
    "title": "reparto.SceneEvent",
    "description": (
        "A scene event (the scene file's events: the robot kidnapped, an obstacle added or removed), "
        "unseen by the robot, written at the first tick at or after its time."
    ),
    "type": "object",
    "required": ["tick", "t_s", "at_s", "kind", "text"],
    "additionalProperties": False,
    "properties": {
        "tick": {"type": "integer", "description": "the first tick at or after the event"},
        "t_s": {"type": "number", "description": "that tick's sim time, seconds since mission start"},
        "at_s": {"type": "number", "description": "the event's time in the scene file, s"},
        "kind": {"type": "string", "enum": ["kidnap", "add_obstacle", "remove_obstacle"]},
        "name": {"type": ["string", "null"], "description": "the obstacle added or removed"},
        "pose": {
            "type": ["array", "null"],
            "items": {"type": "number"},
            "description": "kidnap: where the robot was put, [x m, y m, yaw rad] in frame world",
        },
        "source": {"type": "string", "description": "path:line:col of the event in the scene file"},
        "text": {"type": "string", "description": "the event in words"},
    },
}


@dataclass(frozen=True)
class Channel:
    """One logged topic: how it is encoded and when it is written."""

    topic: str
    encoding: str  # "json" or "protobuf"
    schema: str  # JSON Schema title, or protobuf full name
    rate: str
    what: str


JSON_SCHEMAS = {
    s["title"]: s
    for s in (TREE_STRUCTURE_SCHEMA, TREE_TICK_SCHEMA, BLACKBOARD_SCHEMA, POSE_ERROR_SCHEMA, SCENE_EVENT_SCHEMA)
}

CHANNELS: tuple[Channel, ...] = (
    Channel(
        "/tree/structure",
        "json",
        "reparto.TreeStructure",
        "at start; again if the tree changes",
        "node ids, names, kinds, parameters, parent/children, mission-file source, remapped ports, "
        "the port kinds each node writes (blackboard key -> kind)",
    ),
    Channel(
        "/tree/ticks",
        "json",
        "reparto.TreeTick",
        "every tick",
        "tick number, sim time, root status, each visited node's status and feedback",
    ),
    Channel(
        "/blackboard",
        "json",
        "reparto.BlackboardWrites",
        "every tick with writes",
        "the keys written that tick, values summarized when large",
    ),
    Channel(
        "/blackboard/snapshot",
        "json",
        "reparto.BlackboardWrites",
        "first tick, then every 5 s of sim time",
        "the whole blackboard, so replay can seek without reading from the start",
    ),
    Channel(
        "/map",
        "protobuf",
        "foxglove.Grid",
        "once, at start (when the site is known)",
        "occupancy map in map grey (uint8 fields red, green, blue, alpha) and uint8 'occupied': "
        "100 = obstacle, 0 = free, 255 = unknown",
    ),
    Channel(
        "/scene",
        "protobuf",
        "foxglove.SceneUpdate",
        "at start; at each scene event",
        "walls, furniture, tables (frame world), the scene's unmapped obstacles (namespace 'unmapped'), "
        "parcels locked to their parcel_<id> frames; events: an obstacle added or removed, a kidnap marker",
    ),
    Channel(
        "/robot/model",
        "protobuf",
        "foxglove.SceneUpdate",
        "once, at start",
        "the robot's URDF visuals, each link locked to its frame (namespace 'robot'); "
        "the estimated base as a translucent ghost in frame est/<base> (namespace 'robot_est')",
    ),
    Channel(
        "/tf",
        "protobuf",
        "foxglove.FrameTransforms",
        "when a pose changed, at most 10 Hz, every frame at least once a second; camera: with each image",
        "world-><base> (truth, else estimate), world-><base>_est, <base>-><laser>, "
        "<base>->the links the telemetry gives (arm, gripper), <base>->the other URDF joints' links, "
        "world->parcel_<id>, <armbase>-><camera> (at each image's stamp); the names are the robot "
        "description's frames: (docs/log-format.md)",
    ),
    Channel(
        "/robot/pose",
        "protobuf",
        "foxglove.PoseInFrame",
        "every tick the estimate changed",
        "the estimated base pose (the blackboard key of kind pose_estimate) in frame world",
    ),
    Channel(
        "/robot/pose_true",
        "protobuf",
        "foxglove.PoseInFrame",
        "every tick the true pose changed",
        "ground-truth base pose in frame world",
    ),
    Channel(
        "/robot/pose_error",
        "json",
        "reparto.PoseError",
        "every tick the estimate or the truth changed (both known)",
        "localization error: position (m) and heading (rad) of the estimate against ground truth",
    ),
    Channel(
        "/particles",
        "protobuf",
        "foxglove.PosesInFrame",
        "when changed, at most 2 Hz",
        "the estimator's particles (the key of kind particles: Nx3 x, y, yaw), evenly subsampled to at most 200",
    ),
    Channel(
        "/scan",
        "protobuf",
        "foxglove.LaserScan",
        "when the scan's stamp changed (laser rate)",
        "planar laser scan in the laser's frame (child of the base)",
    ),
    Channel(
        "/route",
        "protobuf",
        "foxglove.PosesInFrame",
        "when the route changed",
        "the planned route (the key of kind route: list of Pose2D) in frame world",
    ),
    Channel(
        "/map/obstacles",
        "protobuf",
        "foxglove.SceneUpdate",
        "when the recorded obstacles were written",
        "the obstacle points the robot recorded (the key of kind recorded_obstacles; the map lacks them), one entity; "
        "deleted when forgotten",
    ),
    Channel(
        "/camera/wrist",
        "protobuf",
        "foxglove.CompressedImage",
        "for every frame taken",
        "wrist camera, JPEG (quality 85), in the camera's optical frame",
    ),
    Channel(
        "/camera/wrist/calibration",
        "protobuf",
        "foxglove.CameraCalibration",
        "with every frame",
        "the image's pinhole intrinsics (no distortion), in the camera's optical frame",
    ),
    Channel(
        "/joint_states",
        "protobuf",
        "foxglove.JointStates",
        "when a joint moved by more than 1e-4 rad (m)",
        "arm joints (rad) and 'gripper' (opening width, m)",
    ),
    Channel(
        "/log",
        "protobuf",
        "foxglove.Log",
        "for every message",
        "skill and runner messages; name = the node that emitted it",
    ),
    Channel(  # last: the channel ids of older logs stay as they were
        "/events",
        "json",
        "reparto.SceneEvent",
        "at each scene event",
        "the scene's events (kidnap, obstacle added or removed) as they happen; the viewer's timeline marks them",
    ),
)

BY_TOPIC = {c.topic: c for c in CHANNELS}


def schema_bytes(title: str) -> bytes:
    """The JSON Schema document for a JSON channel, as written into the file."""
    return json.dumps(JSON_SCHEMAS[title], sort_keys=True, separators=(",", ":")).encode()
