"""What of a tick the log writes: the recorder's rates and change tests.

A tick hands the recorder everything (the tick record, the robot's
telemetry, the whole blackboard) but the log keeps much less: the scan only
when its stamp changed, the transforms at most ``tf_hz`` and only the frames
that moved, the particles at most ``particles_hz`` and subsampled, large
blackboard values as a summary. The pose estimate, the particles, the
route and the recorded obstacles are found by their ports' kinds
(:mod:`reparto.framework.kinds`) in the tree the selector was given
(:meth:`TickSelector.structure`), under the keys the mission mapped them
to; where two keys of one kind exist, the one written last is drawn.
:class:`TickSelector` makes those decisions
and returns a small :class:`LoggedTick`; the encoder
(:mod:`.recorder`'s ``LogWriter``) turns it into MCAP records.

Why the split: the selection is cheap and needs the full tick, the encoding
is the expensive part and needs only the selection. The
:class:`~reparto.framework.log.process.ProcessRecorder` selects on the
mission's thread and sends the child only what it will write (about 1 kB a
tick instead of ~60 kB of particles, records and telemetry), and the
in-process recorder runs the same selector, so both write the same bytes.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import kinds
from ..ticks import LazyPoses, LogMessage, Telemetry, TickRecord
from ..world import CameraFrame, JointStates, LaserScan, Pose2D
from . import frames as fr
from .values import compact_values, repr_value

JOINT_EPS = 1e-4
"""rad (or m): joint motion below this is not written again."""
TF_EPS = 5e-4
"""m (and rotation-matrix entries, ~0.03 deg): a frame that moved less is
not written again (the PD-held arm trembles by less while the base drives)."""


_NONE = object()


_ROWS: dict[tuple[int, int], np.ndarray] = {}
"""The rows :func:`subsample` picks, by (rows, at most): the same every time
(a ``linspace`` each call was most of the particles' selection)."""


def subsample(a: np.ndarray, max_n: int) -> np.ndarray:
    """At most ``max_n`` rows of ``a``, evenly spaced (deterministic)."""
    n = len(a)
    if n <= max_n:
        return a
    rows = _ROWS.get((n, max_n))
    if rows is None:
        rows = np.linspace(0, n - 1, max_n).astype(int)
        rows.setflags(write=False)
        if len(_ROWS) < 64:
            _ROWS[(n, max_n)] = rows
    return a[rows]


@dataclass(slots=True)
class LoggedTick:
    """The part of one tick that the log writes (everything else is dropped).

    ``writes`` / ``snapshot`` are blackboard values made small by
    :func:`~reparto.framework.log.values.compact`; the world fields are
    ``None`` (or empty) when nothing is written this tick; ``nodes`` are the
    tick record's ``(id, status, feedback)`` as plain tuples; ``transforms`` are
    ``(parent, child, T_parent_child)`` with a 4x4 matrix or a Pose2D.
    """

    tick: int
    t_s: float
    root_status: str
    nodes: tuple
    writes: dict | None = None
    snapshot: dict | None = None
    messages: tuple[LogMessage, ...] = ()
    pose_est: Pose2D | None = None
    pose_true: Pose2D | None = None
    scan: LaserScan | None = None
    joints: JointStates | None = None
    frames: list[CameraFrame] = field(default_factory=list)
    transforms: list | None = None
    particles: np.ndarray | None = None
    route: np.ndarray | None = None
    obstacles: np.ndarray | None = None
    pose_error: tuple[float, float] | None = None
    tf_input: tuple | None = None
    """``(est, truth, link names, object names, T_world_frames, T_base_laser)``
    when /tf is due (at most ``tf_hz``): the links' and objects' 4x4 world
    poses stacked in one N x 4 x 4 array (one buffer to send, not one an
    entry); :meth:`TickSelector.refine` turns it into ``transforms`` (the
    frames that moved)."""


class TickSelector:
    """Decides, tick by tick, what the log writes (stateful: it remembers
    what was written last). ``robot_frames``: the names of the robot's
    frames on /tf (default: :func:`~.frames.robot_frames`)."""

    def __init__(
        self,
        *,
        robot_frames: fr.RobotFrames | None = None,
        particles_hz: float = 2.0,
        max_particles: int = 200,
        tf_hz: float = 10.0,
        snapshot_period_s: float = 5.0,
        tf_keyframe_period_s: float = 1.0,
    ):
        self._frames = fr.robot_frames(robot_frames)
        self._particles_period = 1.0 / particles_hz if particles_hz > 0 else float("inf")
        self._tf_period = 1.0 / tf_hz if tf_hz > 0 else 0.0
        self._tf_keyframe_period = tf_keyframe_period_s
        self._snapshot_period = snapshot_period_s
        self._max_particles = max_particles
        self._last: dict[str, Any] = {}
        self._last_t: dict[str, float] = {}
        self._last_tf: tuple[list[str], np.ndarray | None] = ([], None)
        self._T_base_laser: Pose2D | None = None
        self._warned: set[str] = set()
        self._kinds = kinds.KindKeys()

    def structure(self, nodes) -> None:
        """The tree as built: where its ports of each kind are stored."""
        self._kinds = kinds.KindKeys(nodes)

    def __call__(self, record: TickRecord, tel: Telemetry | None, bb: Mapping[str, Any]) -> LoggedTick:
        t = float(record.t_s)
        # the nodes as plain (id, status, feedback) tuples: pickled without a call a node
        out = LoggedTick(
            int(record.tick), t, record.root_status, tuple(map(tuple, record.nodes)), messages=tuple(record.messages)
        )
        if record.blackboard:
            out.writes = compact_values(record.blackboard)
        if self._due("snapshot", t, self._snapshot_period):
            out.snapshot = compact_values(bb)

        self._kinds.update(record.blackboard)
        est = self._kinds.get(bb, kinds.POSE_ESTIMATE)
        est = est if isinstance(est, Pose2D) else None
        truth = tel.robot_pose_true if tel is not None else None
        # an estimate not written again is the same object, equal to itself
        # (a dataclass compares its fields' tuples, identity first): no __eq__ call
        if est is not None and self._last.get("est") is not est and self._changed("est", est):
            out.pose_est = est
        if truth is not None and self._changed("truth", truth):
            out.pose_true = truth
        if (out.pose_est is not None or out.pose_true is not None) and est is not None and truth is not None:
            out.pose_error = pose_error(est, truth)
        if tel is not None:
            self._telemetry(t, tel, est, truth, out)

        particles = self._kinds.get(bb, kinds.PARTICLES)
        if (
            isinstance(particles, np.ndarray)
            and particles.ndim == 2
            and particles.shape[1] >= 3
            and t - self._last_t.get(kinds.PARTICLES, -np.inf) >= self._particles_period - 1e-9
            and not _same_array(self._last.get(kinds.PARTICLES), particles)
        ):
            self._last[kinds.PARTICLES] = particles.copy()
            self._last_t[kinds.PARTICLES] = t
            out.particles = np.array(subsample(particles[:, :3], self._max_particles), dtype=float)  # rows, then copied

        route = self._kinds.get(bb, kinds.ROUTE)
        if route is not None and self._changed(kinds.ROUTE, _route_key(route)):
            out.route = route_array(route)
            key = str(self._kinds.key(kinds.ROUTE))  # not None: a route value was found under it
            if out.route is None and key not in self._warned:  # drawn on /route: say once why not
                self._warned.add(key)
                text = (
                    f"blackboard '{key}' = {repr_value(route)['repr']} is not a route (a list of poses or an "
                    "Nx2/Nx3 array); kept on /blackboard, not drawn on /route"
                )
                out.messages += (LogMessage("WARNING", "log", text),)
                print(f"reparto: warning: {text}", file=sys.stderr)

        obstacles = self._kinds.get(bb, kinds.OBSTACLES)
        if obstacles is not self._last.get(kinds.OBSTACLES, _NONE):  # a write binds a new object
            self._last[kinds.OBSTACLES] = obstacles
            out.obstacles = _points_xy(obstacles)
        return out

    def _telemetry(self, t: float, tel: Telemetry, est, truth, out: LoggedTick) -> None:
        scan = tel.scan
        if scan is not None:
            self._T_base_laser = scan.T_base_laser
            if self._changed("scan_stamp", scan.stamp_s):
                out.scan = scan
        out.joints = tel.joints
        if tel.new_frames:
            out.frames = list(tel.new_frames)
        if (est is not None or truth is not None or tel.link_poses_true or tel.object_poses_true) and self._due(
            "tf", t, self._tf_period
        ):
            links, objects = _poses(tel.link_poses_true), _poses(tel.object_poses_true)
            poses = [*links.values(), *objects.values()]
            out.tf_input = (
                est,
                truth,
                tuple(links),
                tuple(objects),
                np.array(poses) if poses else None,
                self._T_base_laser,
            )

    def refine(self, lt: LoggedTick) -> LoggedTick:
        """The second, value-based half of the selection (the log process's
        side: it costs numpy time the tick should not pay): joint states only
        when a joint moved, /tf only for the frames that moved."""
        if lt.joints is not None and not self._joints_moved(lt.joints):
            lt.joints = None
        if lt.tf_input is not None:
            lt.transforms = self._transforms(lt.t_s, *lt.tf_input)
            lt.tf_input = None
        return lt

    def _transforms(self, t: float, est, truth, links: tuple, objects: tuple, T_all, laser) -> list | None:
        """The /tf entries of a tick where /tf is due: the bases whenever
        they moved, the arm links (relative to the true base: they change
        only when the arm moves) and the parcels (relative to the world)
        when they moved, and every frame once a second."""
        keyframe = t - self._last_t.get("tf_key", -np.inf) >= self._tf_keyframe_period - 1e-9
        frames = self._frames
        link_parent = frames.base if truth is not None else fr.WORLD
        names = list(links) + list(objects)
        parents = [link_parent] * len(links) + [fr.WORLD] * len(objects)
        changed = []
        if names:
            T_all = np.array(T_all, dtype=float)
            n_links = len(links)
            if truth is not None and n_links:
                T_all[:n_links] = truth.inverse().matrix() @ T_all[:n_links]
            last_names, last_T = self._last_tf
            if keyframe or last_names != names or last_T is None:
                moved = np.ones(len(names), dtype=bool)
            else:
                moved = np.abs(T_all - last_T).reshape(len(names), -1).max(axis=1) > TF_EPS
                T_all = np.where(moved[:, None, None], T_all, last_T)  # keep the written pose as reference
            self._last_tf = (names, T_all)
            changed = [(parents[i], names[i], T_all[i]) for i in np.flatnonzero(moved)]
        bases_moved = self._changed("tf_bases", (est, truth))
        if not changed and not bases_moved:
            return None
        if keyframe:
            self._last_t["tf_key"] = t
        tfs: list = []
        if est is not None:
            tfs.append((fr.WORLD, frames.base_est, est))
        if truth is not None:
            tfs.append((fr.WORLD, frames.base, truth))
        elif est is not None:
            tfs.append((fr.WORLD, frames.base, est))  # no truth (a replayed or real robot): the estimate
        if laser is not None and (keyframe or self._changed("tf_laser", laser)):
            tfs.append((frames.base, frames.laser, laser))
        tfs.extend(changed)
        return tfs

    def _joints_moved(self, j: JointStates) -> bool:
        """Joint states are written when a joint moved (by more than
        ``JOINT_EPS``), not while the arm rests (most of a mission)."""
        q = np.append(np.asarray(j.positions, float), j.gripper_width_m)
        last = self._last.get("joints")
        if last is not None and last.shape == q.shape and np.max(np.abs(last - q)) <= JOINT_EPS:
            return False
        self._last["joints"] = q
        return True

    def _changed(self, key: str, value: Any) -> bool:
        try:
            same = key in self._last and bool(self._last[key] == value)
        except Exception:  # noqa: BLE001 - a value without a plain == (a tuple of arrays): say changed
            same = False
        if same:
            return False
        self._last[key] = value
        return True

    def _due(self, key: str, t: float, period: float) -> bool:
        last = self._last_t.get(key)
        if last is not None and t - last < period - 1e-9:
            return False
        self._last_t[key] = t
        return True


def pose_error(est: Pose2D, truth: Pose2D) -> tuple[float, float]:
    """(position error m, |heading error| rad wrapped to [0, pi]) of an estimate."""
    d = math.atan2(math.sin(est.yaw - truth.yaw), math.cos(est.yaw - truth.yaw))
    return math.hypot(est.x - truth.x, est.y - truth.y), abs(d)


def _poses(poses: Mapping[str, np.ndarray]) -> Mapping[str, np.ndarray]:
    """A telemetry's poses as a plain dict when they are :class:`LazyPoses`
    (read now: looked through twice, names and matrices)."""
    return poses.read() if isinstance(poses, LazyPoses) else poses


def _points_xy(value: Any) -> np.ndarray:
    """A K x 2 array of points (copied), or an empty one for anything else."""
    try:
        a = np.array(value, dtype=float) if value is not None else np.zeros((0, 2))
    except (TypeError, ValueError):
        return np.zeros((0, 2))
    return a.reshape(-1, 2) if a.ndim == 2 and a.shape[1] == 2 else np.zeros((0, 2))


def _same_array(a: np.ndarray | None, b: np.ndarray) -> bool:
    return a is not None and a.shape == b.shape and np.array_equal(a, b)


def _route_key(route: Any) -> Any:
    if isinstance(route, np.ndarray):
        return ("nd", route.shape, route.tobytes())
    try:
        return tuple(route)
    except TypeError:
        return repr(route)


def route_array(route: Any) -> np.ndarray | None:
    """A route (list of Pose2D, or Nx2/Nx3 array) as Nx3 (x, y, yaw); None
    for anything else (a mission may write any value under a route's key)."""
    try:
        return _route_rows(route)
    except (TypeError, ValueError, IndexError):
        return None


def _route_rows(route: Any) -> np.ndarray | None:
    if isinstance(route, (str, bytes, dict)):
        return None
    if isinstance(route, np.ndarray):
        a = np.asarray(route, dtype=float)
        if a.ndim == 2 and a.shape[1] >= 2:
            return np.column_stack([a[:, 0], a[:, 1], a[:, 2] if a.shape[1] > 2 else np.zeros(len(a))])
        return None
    rows = []
    for p in route:
        if isinstance(p, Pose2D):
            rows.append((p.x, p.y, p.yaw))
        elif isinstance(p, (tuple, list)) and len(p) >= 2:
            rows.append((float(p[0]), float(p[1]), float(p[2]) if len(p) > 2 else 0.0))
        else:
            return None
    return np.array(rows, dtype=float).reshape(-1, 3)
