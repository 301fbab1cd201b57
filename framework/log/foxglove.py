"""Reparto's world records as Foxglove well-known protobuf messages.

Small pure functions, one per message type, so each is tested alone and the
recorder stays a scheduler. Times are sim seconds since mission start,
written as protobuf Timestamps; frame names are in :mod:`.frames` (the
robot's are its URDF link names).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.JointState_pb2 import JointState
from foxglove_schemas_protobuf.JointStates_pb2 import JointStates as FgJointStates
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan as FgLaserScan
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate  # noqa: F401 - a schema of the recorder
from foxglove_schemas_protobuf.Vector2_pb2 import Vector2
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from ..ticks import LogMessage
from ..world import CameraFrame, JointStates, LaserScan, OccupancyMap, Pose2D
from . import frames as fr

WORLD = fr.WORLD

MAP_OCCUPIED, MAP_FREE, MAP_UNKNOWN = 100, 0, 255
"""Cell values of the ``occupied`` uint8 field of /map."""

_LOG_LEVELS = {"DEBUG": Log.DEBUG, "INFO": Log.INFO, "WARNING": Log.WARNING, "WARN": Log.WARNING, "ERROR": Log.ERROR}


def stamp(t_s: float) -> Timestamp:
    """Sim seconds -> protobuf Timestamp (nanosecond resolution)."""
    ns = time_ns(t_s)
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def time_ns(t_s: float) -> int:
    """Sim seconds -> integer nanoseconds (MCAP log time); negative clamps to 0."""
    return max(0, int(round(t_s * 1e9)))


def yaw_quaternion(yaw_rad: float) -> Quaternion:
    """Rotation by ``yaw_rad`` about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2.0), w=math.cos(yaw_rad / 2.0))


def pose2d_pose(p: Pose2D) -> Pose:
    """A planar pose as a 3D Pose in the plane z = 0."""
    return Pose(position=Vector3(x=p.x, y=p.y, z=0.0), orientation=yaw_quaternion(p.yaw))


def matrix_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """A 3x3 rotation matrix -> unit quaternion (x, y, z, w), w >= 0 (Shepperd's method)."""
    m00, m11, m22 = R[0, 0], R[1, 1], R[2, 2]
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = (0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s)
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    return x / n, y / n, z / n, w / n


def frame_transform(t_s: float, parent: str, child: str, T_parent_child: np.ndarray | Pose2D) -> FrameTransform:
    """One transform: a 4x4 homogeneous matrix or a planar pose."""
    if isinstance(T_parent_child, Pose2D):
        p = T_parent_child
        return FrameTransform(
            timestamp=stamp(t_s),
            parent_frame_id=parent,
            child_frame_id=child,
            translation=Vector3(x=p.x, y=p.y, z=0.0),
            rotation=yaw_quaternion(p.yaw),
        )
    T = np.asarray(T_parent_child, dtype=float)
    x, y, z, w = matrix_quaternion(T[:3, :3])
    return FrameTransform(
        timestamp=stamp(t_s),
        parent_frame_id=parent,
        child_frame_id=child,
        translation=Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
        rotation=Quaternion(x=x, y=y, z=z, w=w),
    )


def frame_transforms(transforms: Sequence[FrameTransform]) -> FrameTransforms:
    return FrameTransforms(transforms=list(transforms))


def pose_in_frame(t_s: float, p: Pose2D, frame: str = WORLD) -> PoseInFrame:
    return PoseInFrame(timestamp=stamp(t_s), frame_id=frame, pose=pose2d_pose(p))


def poses_in_frame(t_s: float, poses_xyyaw: np.ndarray, frame: str = WORLD) -> PosesInFrame:
    """An Nx3 array of (x_m, y_m, yaw_rad) as PosesInFrame."""
    a = np.asarray(poses_xyyaw, dtype=float).reshape(-1, 3)
    half = a[:, 2] * 0.5
    qz, qw = np.sin(half).tolist(), np.cos(half).tolist()
    xs, ys = a[:, 0].tolist(), a[:, 1].tolist()
    msg = PosesInFrame(timestamp=stamp(t_s), frame_id=frame)
    add = msg.poses.add
    for i in range(len(xs)):
        p = add()
        p.position.x = xs[i]
        p.position.y = ys[i]
        p.orientation.z = qz[i]
        p.orientation.w = qw[i]
    return msg


MAP_GREY = {MAP_FREE: 254, MAP_OCCUPIED: 0, MAP_UNKNOWN: 205}
"""Grey level of each cell value as Foxglove draws /map: ROS map_server's
"map" colours (free white, obstacle black, unknown grey)."""


def grid(t_s: float, m: OccupancyMap) -> Grid:
    """An occupancy map as a Grid (row 0 = bottom = lowest world y, as in
    Foxglove). Each cell is five bytes: ``red``, ``green``, ``blue``,
    ``alpha`` (uint8: Foxglove draws a Grid with these fields in exactly
    these colours, map grey) and ``occupied`` (the cell value, for readers)."""
    cells = np.where(m.occupied, MAP_OCCUPIED, MAP_FREE).astype(np.uint8)
    if m.unknown is not None:
        cells[np.asarray(m.unknown, dtype=bool)] = MAP_UNKNOWN
    rows, cols = cells.shape
    lut = np.zeros(256, dtype=np.uint8)
    for value, shade in MAP_GREY.items():
        lut[value] = shade
    grey = lut[cells]
    data = np.stack([grey, grey, grey, np.full_like(grey, 255), cells], axis=-1)
    u8 = PackedElementField.UINT8
    fields = [
        PackedElementField(name=n, offset=i, type=u8)
        for i, n in enumerate(("red", "green", "blue", "alpha", "occupied"))
    ]
    return Grid(
        timestamp=stamp(t_s),
        frame_id=WORLD,
        pose=pose2d_pose(m.origin),
        column_count=cols,
        cell_size=Vector2(x=m.resolution_m, y=m.resolution_m),
        row_stride=cols * 5,
        cell_stride=5,
        fields=fields,
        data=np.ascontiguousarray(data).tobytes(),
    )


def grid_cells(g: Grid) -> tuple[np.ndarray, float, Pose2D]:
    """Back from :func:`grid`: (uint8 cells rows x cols, resolution m, origin pose)."""
    cols = g.column_count
    offset = next((f.offset for f in g.fields if f.name == "occupied"), 0)
    raw = np.frombuffer(g.data, dtype=np.uint8).reshape(-1, g.row_stride)
    cells = raw[:, offset :: g.cell_stride][:, :cols]
    q = g.pose.orientation
    yaw = 2.0 * math.atan2(q.z, q.w)
    return np.ascontiguousarray(cells), g.cell_size.x, Pose2D(g.pose.position.x, g.pose.position.y, yaw)


def laser_scan(s: LaserScan, frame: str) -> FgLaserScan:
    """A scan in its own frame (the laser's, ``frame``); ``pose`` is the laser frame's origin (identity)."""
    n = len(s.ranges_m)
    return FgLaserScan(
        timestamp=stamp(s.stamp_s),
        frame_id=frame,
        pose=Pose(orientation=Quaternion(w=1.0)),
        start_angle=s.angle_min_rad,
        end_angle=s.angle_min_rad + s.angle_increment_rad * max(n - 1, 0),
        ranges=np.asarray(s.ranges_m, dtype=float).tolist(),
    )


def joint_states(j: JointStates) -> FgJointStates:
    pos, vel = np.asarray(j.positions, float).tolist(), np.asarray(j.velocities, float).tolist()
    joints = [
        JointState(name=n, position=pos[i], velocity=vel[i] if i < len(vel) else 0.0) for i, n in enumerate(j.names)
    ]
    joints.append(JointState(name="gripper", position=float(j.gripper_width_m), velocity=0.0))
    return FgJointStates(timestamp=stamp(j.stamp_s), joints=joints)


def compressed_image(f: CameraFrame, quality: int = 85, frame: str = "") -> CompressedImage:
    """An RGB frame as JPEG (OpenCV encodes BGR, hence the channel swap), in
    the camera's optical ``frame`` (none given: the image alone)."""
    ok, buf = cv2.imencode(
        ".jpg", cv2.cvtColor(np.asarray(f.rgb, dtype=np.uint8), cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    if not ok:
        raise ValueError("JPEG encoding failed")
    return CompressedImage(timestamp=stamp(f.stamp_s), frame_id=frame, data=buf.tobytes(), format="jpeg")


def camera_calibration(f: CameraFrame, frame: str) -> CameraCalibration:
    """The pinhole model of an image (no distortion, as the simulated camera),
    so Foxglove projects the image into the 3D panel and overlays it."""
    h, w = np.asarray(f.rgb).shape[:2]
    K = np.asarray(f.K, dtype=float).reshape(3, 3)
    P = np.hstack([K, np.zeros((3, 1))])
    return CameraCalibration(
        timestamp=stamp(f.stamp_s),
        frame_id=frame,
        width=int(w),
        height=int(h),
        distortion_model="plumb_bob",
        D=[0.0] * 5,
        K=K.ravel().tolist(),
        R=np.eye(3).ravel().tolist(),
        P=P.ravel().tolist(),
    )


def log(t_s: float, m: LogMessage) -> Log:
    return Log(timestamp=stamp(t_s), level=_LOG_LEVELS.get(m.level.upper(), Log.UNKNOWN), message=m.text, name=m.source)


def pose_from_msg(msg: PoseInFrame) -> Pose2D:
    """Back from :func:`pose_in_frame` (planar part)."""
    q = msg.pose.orientation
    return Pose2D(msg.pose.position.x, msg.pose.position.y, 2.0 * math.atan2(q.z, q.w))
