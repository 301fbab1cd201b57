"""Selected ticks into Foxglove and Reparto messages: the expensive half of a recorder.

:class:`TickEncoder` turns the static world (map, 3D scene, robot model),
the tree structure and each :class:`~.selection.LoggedTick` into
``(topic, log time ns, bytes, sequence)`` messages and hands them to an
``emit`` callback: the MCAP file (:class:`~.recorder.LogWriter`) and the
live feed (:class:`~.live.FoxgloveLive`) share it, so both carry the same
channels and the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..ticks import LogMessage, NodeInfo
from ..world import Pose2D, SiteInfo
from . import foxglove as fx
from . import frames as fr
from . import scene3d
from .events import DueEvents, event_record
from .selection import LoggedTick, TickSelector
from .values import dumps, to_json, utf8_text

TICK_INDEX_EVERY = 100
"""Every this many ticks the (tick, log time) pair goes into the seek index."""

STATIC_TOPICS = ("/map", "/scene", "/robot/model", "/tree/structure")
"""Topics written once (or at events): a live client that joins late needs them again."""

Emit = Callable[[str, int, bytes, int], None]


class TickEncoder:
    """Encodes for one run; ``emit(topic, ns, data, seq)`` receives every message.

    ``scene``: the :class:`~reparto.framework.scene.Scene` (walls, furniture,
    tables, parcels, events) drawn on ``/scene``; ``robot_urdf``: the
    robot's URDF, drawn on ``/robot/model`` (both optional);
    ``robot_frames``: the names of the robot's frames (default:
    :func:`~.frames.robot_frames`).
    """

    def __init__(
        self,
        emit: Emit,
        site: SiteInfo | None = None,
        *,
        scene=None,
        robot_urdf=None,
        robot_frames: fr.RobotFrames | None = None,
        jpeg_quality: int = 85,
    ):
        self._add = emit
        self._site, self._scene, self._urdf = site, scene, robot_urdf
        self._frames = frames = fr.robot_frames(robot_frames)
        self._jpeg_quality = jpeg_quality
        self._events = DueEvents(scene.events if scene is not None else ())
        self._urdf_joints: list = []
        self._fixed_tf: list | None = None
        self._laser_z = 0.0
        if robot_urdf is not None:
            self._urdf_joints = scene3d.urdf_joint_frames(robot_urdf)
            for _kind, _parent, child, T in self._urdf_joints:
                if child == frames.laser:
                    self._laser_z = float(T[2, 3])
        self._refine = TickSelector(robot_frames=frames).refine
        self._tf_key_t = -np.inf
        self.tick_index: list[tuple[int, int]] = []
        self._n_ticks = 0

    def start(self) -> None:
        """The static world at log time 0: the map, the 3D scene, the robot model."""
        site, scene, robot_urdf = self._site, self._scene, self._urdf
        if site is not None:
            self._add("/map", 0, fx.grid(0.0, site.map).SerializeToString(), 0)
        if scene is not None:
            self._add("/scene", 0, scene3d.site_entities(0.0, scene).SerializeToString(), 0)
            self._add("/scene", 0, scene3d.parcel_entities(0.0, scene).SerializeToString(), 0)
        if robot_urdf is not None:
            self._add("/robot/model", 0, scene3d.urdf_entities(0.0, robot_urdf).SerializeToString(), 0)
            self._add(
                "/robot/model",
                0,
                scene3d.urdf_entities(
                    0.0,
                    robot_urdf,
                    ns="robot_est",
                    frame_prefix=fr.EST_PREFIX,
                    rgba_override=scene3d.EST_RGBA,
                    links=[self._frames.base],
                ).SerializeToString(),
                0,
            )

    def structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        body = {
            "t_s": float(t_s),
            "nodes": [
                {
                    "id": n.id,
                    "name": n.name,
                    "kind": n.kind,
                    "parent": n.parent,
                    "children": list(n.children),
                    "skill": n.skill,
                    "params": to_json(dict(n.params)),
                    "source": n.source,
                    "ports": dict(n.ports),
                    "kinds": dict(n.kinds),
                }
                for n in nodes
            ],
        }
        self._add("/tree/structure", fx.time_ns(t_s), dumps(body), 0)

    def _scene_events(self, tick: int, t: float, ns: int, seq: int) -> None:
        """The scene events due by this tick: drawn on ``/scene``, recorded on ``/events``."""
        for ev in self._events.pop_due(t):
            self._add("/scene", ns, scene3d.event_update(t, ev).SerializeToString(), seq)
            self._add("/events", ns, dumps(event_record(tick, t, ev)), seq)

    def _fixed_joints(self, links) -> list:
        """The URDF's joints the log does not move itself, found at the
        first /tf: the fixed mounts and the wheels (drawn unspun), but for
        the links the log places (the base, the laser, and ``links``: those
        the robot's telemetry gives, the arm and the gripper); and the
        estimate's ghost on the estimated base."""
        placed = {self._frames.base, self._frames.laser, *links}
        out = [
            (parent, child, T)
            for kind, parent, child, T in self._urdf_joints
            if kind in ("fixed", "continuous") and child not in placed
        ]
        if self._urdf is not None:
            out.append((self._frames.base_est, fr.EST_PREFIX + self._frames.base, np.eye(4)))
        return out

    def _robot(self, lt: LoggedTick, t: float, ns: int, seq: int) -> None:
        """The robot's channels: poses, scan, joints, camera and /tf."""
        add = self._add
        frames = self._frames
        if lt.pose_est is not None:
            add("/robot/pose", ns, fx.pose_in_frame(t, lt.pose_est).SerializeToString(), seq)
        if lt.pose_true is not None:
            add("/robot/pose_true", ns, fx.pose_in_frame(t, lt.pose_true).SerializeToString(), seq)
        if lt.pose_error is not None:
            add(
                "/robot/pose_error",
                ns,
                dumps({"t_s": t, "position_m": lt.pose_error[0], "heading_rad": lt.pose_error[1]}),
                seq,
            )
        if lt.scan is not None:
            add("/scan", fx.time_ns(lt.scan.stamp_s), fx.laser_scan(lt.scan, frames.laser).SerializeToString(), seq)
        if lt.joints is not None:
            add("/joint_states", ns, fx.joint_states(lt.joints).SerializeToString(), seq)
        for f in lt.frames:
            fns = fx.time_ns(f.stamp_s)
            add(
                "/tf",
                fns,
                fx.frame_transforms(
                    [fx.frame_transform(f.stamp_s, frames.armbase, frames.camera, f.T_armbase_camera)]
                ).SerializeToString(),
                seq,
            )
            add("/camera/wrist/calibration", fns, fx.camera_calibration(f, frames.camera).SerializeToString(), seq)
            add(
                "/camera/wrist",
                fns,
                fx.compressed_image(f, self._jpeg_quality, frames.camera).SerializeToString(),
                seq,
            )
        if lt.transforms:
            tfs = [
                fx.frame_transform(
                    t, p, c, T.matrix(self._laser_z) if c == frames.laser and isinstance(T, Pose2D) else T
                )
                for p, c, T in lt.transforms
            ]
            if self._fixed_tf and t - self._tf_key_t >= 1.0 - 1e-9:  # the URDF's fixed joints, once a second
                self._tf_key_t = t
                tfs += [fx.frame_transform(t, p, c, T) for p, c, T in self._fixed_tf]
            add("/tf", ns, fx.frame_transforms(tfs).SerializeToString(), seq)

    def tick(self, lt: LoggedTick) -> None:
        if self._fixed_tf is None and lt.tf_input is not None:
            self._fixed_tf = self._fixed_joints(lt.tf_input[2])
        lt = self._refine(lt)
        t, ns, seq = lt.t_s, fx.time_ns(lt.t_s), lt.tick & 0xFFFFFFFF
        add = self._add
        body = {
            "tick": lt.tick,
            "t_s": t,
            "root_status": lt.root_status,
            "nodes": [{"id": n[0], "status": n[1], "feedback": n[2]} for n in lt.nodes],
        }
        add("/tree/ticks", ns, dumps(body), seq)
        if self._n_ticks % TICK_INDEX_EVERY == 0:
            self.tick_index.append((lt.tick, ns))
        self._n_ticks += 1
        if lt.writes:
            add("/blackboard", ns, dumps({"tick": lt.tick, "t_s": t, "values": to_json(lt.writes)}), seq)
        if lt.snapshot is not None:
            add("/blackboard/snapshot", ns, dumps({"tick": lt.tick, "t_s": t, "values": to_json(lt.snapshot)}), seq)
        for m in lt.messages:
            m = LogMessage(m.level, utf8_text(m.source), utf8_text(m.text))  # protobuf strings must be UTF-8
            add("/log", ns, fx.log(t, m).SerializeToString(), seq)
        if self._events:
            self._scene_events(lt.tick, t, ns, seq)
        self._robot(lt, t, ns, seq)
        if lt.particles is not None:
            add("/particles", ns, fx.poses_in_frame(t, lt.particles).SerializeToString(), seq)
        if lt.route is not None:
            add("/route", ns, fx.poses_in_frame(t, lt.route).SerializeToString(), seq)
        if lt.obstacles is not None:
            add("/map/obstacles", ns, scene3d.recorded_obstacles(t, lt.obstacles).SerializeToString(), seq)
