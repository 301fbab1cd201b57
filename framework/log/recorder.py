"""The MCAP recorder: every tick of a mission, and the robot's world, into one file.

A recorder is a :class:`~reparto.framework.observer.TickObserver` of the
runner (``on_structure`` / ``on_tick`` / ``on_close``). Written directly
(synthetic logs, benchmarks), the same calls are
:meth:`~McapRecorder.write_structure` once (and again if the tree changes),
:meth:`~McapRecorder.write_tick` after every tick and
:meth:`~McapRecorder.close` exactly when the run ends (idempotent; safe to
call from a signal handler or a ``finally``). Channels and rates are the
table in :mod:`.schemas`; docs/log-format.md describes them.

Why it is shaped like this:

* write_tick is on the tick's critical path, so it only encodes what changed
  (scan stamp, route, particles at most ``particles_hz``, transforms at most
  ``tf_hz``) and, with ``threaded=True``, hands the encoded bytes to a
  writer thread that does the MCAP framing and zstd compression (zstd
  releases the GIL). bench/log_recording.py measures both modes.
* the file is written unbuffered by the process (chunks go straight to the
  OS), so after SIGKILL every finished chunk is on disk and readable.
* a close() that arrives while write_tick runs (a signal) is deferred to the
  end of that write_tick, so the MCAP writer is never re-entered.
"""

from __future__ import annotations

import atexit
import json
import os
import queue
import sys
import threading
import weakref
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema

from ..errors import LogWriteError, describe_write_error
from ..observer import TickObserver
from ..ticks import LogMessage, NodeInfo, Telemetry, TickRecord
from ..world import Pose2D, SiteInfo
from . import foxglove as fx
from .schemas import CHANNELS, FORMAT_VERSION, LIBRARY, PROFILE, schema_bytes
from .values import dumps, repr_value, to_json, utf8_text

_PROTO_CLASSES = {
    "foxglove.Grid": fx.Grid,
    "foxglove.FrameTransforms": fx.FrameTransforms,
    "foxglove.PoseInFrame": fx.PoseInFrame,
    "foxglove.PosesInFrame": fx.PosesInFrame,
    "foxglove.LaserScan": fx.FgLaserScan,
    "foxglove.CompressedImage": fx.CompressedImage,
    "foxglove.JointStates": fx.FgJointStates,
    "foxglove.Log": fx.Log,
}

TICK_INDEX_EVERY = 100
"""Every this many ticks the (tick, log time) pair goes into the seek index."""


class _UnbufferedFile:
    """A write-only file with no user-space buffer: each write reaches the OS,
    so a SIGKILL loses only the chunk being built, never a written one.
    (Deliberately not an ``io.RawIOBase``: the MCAP writer would wrap that in
    a BufferedWriter.)"""

    def __init__(self, path: str):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, b) -> int:  # type: ignore[override]
        view = memoryview(b)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(b)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


JOINT_EPS = 1e-4
"""rad (or m): joint motion below this is not written again."""
TF_EPS = 5e-4
"""m (and rotation-matrix entries, ~0.03 deg): a frame that moved less is
not written again (the PD-held arm trembles by less while the base drives)."""


class McapRecorder(TickObserver):
    """Writes one run's log. See the module docstring for the call protocol.

    ``metadata``: the run's facts (mission text, scene, seed, versions,
    command line), stored as the MCAP metadata record ``reparto.run``;
    ``site``: the map and named places, stored as /map and ``reparto.site``.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        metadata: Mapping[str, Any],
        site: SiteInfo | None = None,
        *,
        threaded: bool = True,
        chunk_size: int = 512 * 1024,
        particles_hz: float = 2.0,
        max_particles: int = 200,
        tf_hz: float = 10.0,
        snapshot_period_s: float = 5.0,
        jpeg_quality: int = 85,
    ):
        self.path = os.fspath(path)
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        self._file = _UnbufferedFile(self.path)
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=f"{LIBRARY} reparto")
        self._channel_ids: dict[str, int] = {}
        for ch in CHANNELS:
            if ch.encoding == "json":
                sid = self._writer.register_schema(ch.schema, "jsonschema", schema_bytes(ch.schema))
            else:
                sid = register_schema(self._writer, _PROTO_CLASSES[ch.schema])
            self._channel_ids[ch.topic] = self._writer.register_channel(ch.topic, ch.encoding, sid)
        self._writer.add_metadata("reparto.format", {"version": FORMAT_VERSION})
        self._writer.add_metadata("reparto.run", {
            utf8_text(str(k)): utf8_text(v) if isinstance(v, str) else json.dumps(v, sort_keys=True, default=str)
            for k, v in metadata.items()})
        self._site = site
        if site is not None:
            self._writer.add_metadata("reparto.site", {"site": dumps(to_json({
                "locations": site.locations, "tables": site.tables, "marker_length_m": site.marker_length_m,
                "parcel_size_m": site.parcel_size_m})).decode()})
            self._emit_now("/map", 0, fx.grid(0.0, site.map).SerializeToString(), 0)

        self._particles_period = 1.0 / particles_hz if particles_hz > 0 else float("inf")
        self._tf_period = 1.0 / tf_hz if tf_hz > 0 else 0.0
        self._tf_keyframe_period = 1.0
        self._last_tf: tuple[list[str], np.ndarray | None] = ([], None)
        self._snapshot_period = snapshot_period_s
        self._max_particles = max_particles
        self._jpeg_quality = jpeg_quality
        self._last: dict[str, Any] = {}
        self._T_base_laser: Pose2D | None = None
        self._last_t: dict[str, float] = {}
        self._tick_index: list[tuple[int, int]] = []
        self._n_ticks = 0
        self._warned: set[str] = set()
        self._busy = False
        self._pending_close: dict | None = None
        self._closed = False
        self._lock = threading.RLock()
        self._error: BaseException | None = None
        self._queue: queue.SimpleQueue | None = None
        self._thread: threading.Thread | None = None
        if threaded:
            self._queue = queue.SimpleQueue()
            self._thread = threading.Thread(target=self._drain, name="reparto-log-writer", daemon=True)
            self._thread.start()
        ref = weakref.ref(self)
        self._atexit = lambda: (r := ref()) is not None and r.close(
            {"status": "INTERRUPTED", "reason": "process exited without closing the log"})
        atexit.register(self._atexit)

    # ------------------------------------------------------------------ API
    def write_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        """The tree as built (again whenever it changes)."""
        body = {"t_s": float(t_s), "nodes": [
            {"id": n.id, "name": n.name, "kind": n.kind, "parent": n.parent, "children": list(n.children),
             "skill": n.skill, "params": to_json(dict(n.params)), "source": n.source, "ports": dict(n.ports)}
            for n in nodes]}
        self._submit([(self._channel_ids["/tree/structure"], fx.time_ns(t_s), dumps(body), 0)])

    def write_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        """One tick: the tree, the blackboard writes, and the world channels that changed."""
        if self._closed:
            return
        self._busy = True
        try:
            self._submit(self._encode_tick(record, telemetry, blackboard))
        finally:
            self._busy = False
            if self._pending_close is not None:
                self._close_now(self._pending_close)

    def close(self, outcome: Mapping[str, Any] | None = None) -> None:
        """Finalize the file (summary, index, outcome); later calls do nothing."""
        outcome = dict(outcome or {"status": "INTERRUPTED", "reason": "closed without an outcome"})
        if self._busy:  # called from a signal handler in the middle of write_tick
            self._pending_close = outcome
            return
        self._close_now(outcome)

    @property
    def closed(self) -> bool:
        return self._closed

    # the runner's observer calls
    on_structure = write_structure
    on_tick = write_tick

    def on_close(self, outcome) -> None:
        """The run's :class:`~reparto.framework.runner.Outcome` ends the log."""
        self.close(outcome.as_dict())

    def __enter__(self) -> "McapRecorder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close({"status": "INTERRUPTED", "reason": "recorder left without an outcome"})
        elif issubclass(exc_type, KeyboardInterrupt):
            self.close({"status": "INTERRUPTED", "reason": "KeyboardInterrupt"})
        else:
            self.close({"status": "ERROR", "reason": f"{exc_type.__name__}: {exc}"})

    # ------------------------------------------------------------ encoding
    def _encode_tick(self, record: TickRecord, tel: Telemetry | None, bb: Mapping[str, Any]) -> list:
        t = float(record.t_s)
        ns = fx.time_ns(t)
        ids = self._channel_ids
        out = []
        body = {"tick": int(record.tick), "t_s": t, "root_status": record.root_status,
                "nodes": [{"id": n.id, "status": n.status, "feedback": n.feedback} for n in record.nodes]}
        seq = int(record.tick) & 0xFFFFFFFF
        out.append((ids["/tree/ticks"], ns, dumps(body), seq))
        if self._n_ticks % TICK_INDEX_EVERY == 0:
            self._tick_index.append((int(record.tick), ns))
        self._n_ticks += 1
        if record.blackboard:
            out.append((ids["/blackboard"], ns, dumps({"tick": int(record.tick), "t_s": t,
                                                       "values": to_json(dict(record.blackboard))}), seq))
        if self._due("snapshot", t, self._snapshot_period):
            out.append((ids["/blackboard/snapshot"], ns, dumps({"tick": int(record.tick), "t_s": t,
                                                                "values": to_json(dict(bb))}), seq))
        for m in record.messages:
            m = LogMessage(m.level, utf8_text(m.source), utf8_text(m.text))  # protobuf strings must be UTF-8
            out.append((ids["/log"], ns, fx.log(t, m).SerializeToString(), seq))

        est = bb.get("robot_pose_est")
        est = est if isinstance(est, Pose2D) else None
        truth = tel.robot_pose_true if tel is not None else None
        if est is not None and self._changed("est", est):
            out.append((ids["/robot/pose"], ns, fx.pose_in_frame(t, est).SerializeToString(), seq))
        if truth is not None and self._changed("truth", truth):
            out.append((ids["/robot/pose_true"], ns, fx.pose_in_frame(t, truth).SerializeToString(), seq))

        if tel is not None:
            self._encode_telemetry(t, ns, seq, tel, est, truth, out)

        particles = bb.get("particles")
        if isinstance(particles, np.ndarray) and particles.ndim == 2 and particles.shape[1] >= 3 \
                and t - self._last_t.get("particles", -np.inf) >= self._particles_period - 1e-9 \
                and not _same_array(self._last.get("particles"), particles):
            self._last["particles"] = particles.copy()
            self._last_t["particles"] = t
            sub = fx.subsample(particles[:, :3], self._max_particles)
            out.append((ids["/particles"], ns, fx.poses_in_frame(t, sub).SerializeToString(), seq))

        route = bb.get("route")
        if route is not None and self._changed("route", _route_key(route)):
            arr = _route_array(route)
            if arr is not None:
                out.append((ids["/route"], ns, fx.poses_in_frame(t, arr).SerializeToString(), seq))
            else:
                self._warn_once("route", t, ns, seq, out, f"blackboard 'route' = {repr_value(route)['repr']} is not a "
                                "route (a list of poses or an Nx2/Nx3 array); kept on /blackboard, not drawn on /route")
        return out

    def _warn_once(self, key: str, t: float, ns: int, seq: int, out: list, text: str) -> None:
        """A value of a well-known key the world channels cannot draw: one
        WARNING in /log (and on stderr) the first time, never an abort."""
        if key in self._warned:
            return
        self._warned.add(key)
        note = LogMessage("WARNING", "log", utf8_text(text))
        out.append((self._channel_ids["/log"], ns, fx.log(t, note).SerializeToString(), seq))
        print(f"reparto: warning: {text}", file=sys.stderr)

    def _encode_telemetry(self, t, ns, seq, tel: Telemetry, est, truth, out) -> None:
        ids = self._channel_ids
        scan = tel.scan
        if scan is not None:
            self._T_base_laser = scan.T_base_laser
        if scan is not None and self._changed("scan_stamp", scan.stamp_s):
            out.append((ids["/scan"], fx.time_ns(scan.stamp_s), fx.laser_scan(scan).SerializeToString(), seq))
        j = tel.joints
        if j is not None and self._joints_moved(j):
            out.append((ids["/joint_states"], ns, fx.joint_states(j).SerializeToString(), seq))
        for f in tel.new_frames:
            out.append((ids["/camera/wrist"], fx.time_ns(f.stamp_s),
                        fx.compressed_image(f, self._jpeg_quality).SerializeToString(), seq))
        base = est if est is not None else truth
        if base is None and not tel.link_poses_true and not tel.object_poses_true:
            return
        if t - self._last_t.get("tf", -np.inf) < self._tf_period - 1e-9:
            return
        keyframe = t - self._last_t.get("tf_key", -np.inf) >= self._tf_keyframe_period - 1e-9
        laser = self._T_base_laser
        # Arm links relative to the true base (they change only when the arm
        # moves), parcels relative to the world (only when they are moved):
        # each is written when it changed, and all of them once a second.
        link_parent = "base_true" if truth is not None else fx.WORLD
        names = list(tel.link_poses_true) + list(tel.object_poses_true)
        parents = [link_parent] * len(tel.link_poses_true) + [fx.WORLD] * len(tel.object_poses_true)
        changed = []
        if names:
            T_all = np.array(list(tel.link_poses_true.values()) + list(tel.object_poses_true.values()), dtype=float)
            n_links = len(tel.link_poses_true)
            if truth is not None and n_links:
                T_all[:n_links] = truth.inverse().matrix() @ T_all[:n_links]
            last_names, last_T = self._last_tf
            if keyframe or last_names != names:
                moved = np.ones(len(names), dtype=bool)
            else:
                moved = np.abs(T_all - last_T).reshape(len(names), -1).max(axis=1) > TF_EPS
                T_all = np.where(moved[:, None, None], T_all, last_T)  # keep the written pose as reference
            self._last_tf = (names, T_all)
            changed = [(parents[i], names[i], T_all[i]) for i in np.flatnonzero(moved)]
        bases_moved = self._changed("tf_bases", (base, truth))
        if not changed and not bases_moved:
            return
        self._last_t["tf"] = t
        if keyframe:
            self._last_t["tf_key"] = t
        tfs = []
        if base is not None:
            tfs.append(fx.frame_transform(t, fx.WORLD, "base", base))
        if truth is not None:
            tfs.append(fx.frame_transform(t, fx.WORLD, "base_true", truth))
        if laser is not None and (truth is not None or base is not None) and (keyframe or self._changed("tf_laser", laser)):
            tfs.append(fx.frame_transform(t, "base_true" if truth is not None else "base", "laser", laser))
        for parent, name, T in changed:
            tfs.append(fx.frame_transform(t, parent, name, T))
        out.append((ids["/tf"], ns, fx.frame_transforms(tfs).SerializeToString(), seq))

    def _joints_moved(self, j) -> bool:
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

    # -------------------------------------------------------------- writing
    def _submit(self, items: list) -> None:
        if self._error is not None:
            raise LogWriteError(describe_write_error(self._error, self.path)) from self._error
        if self._queue is not None:
            self._queue.put(items)
        else:
            try:
                self._write_items(items)
            except OSError as e:
                self._error = e
                raise LogWriteError(describe_write_error(e, self.path)) from e

    def _emit_now(self, topic: str, ns: int, data: bytes, seq: int) -> None:
        self._writer.add_message(self._channel_ids[topic], ns, data, ns, seq)

    def _write_items(self, items: list) -> None:
        add = self._writer.add_message
        for cid, ns, data, seq in items:
            add(cid, ns, data, ns, seq)

    def _drain(self) -> None:
        q = self._queue
        assert q is not None
        while True:
            items = q.get()
            if items is None:
                return
            if self._error is None:
                try:
                    self._write_items(items)
                except BaseException as e:  # noqa: BLE001 - reported on the next call
                    self._error = e

    def _close_now(self, outcome: dict) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._pending_close = None
            atexit.unregister(self._atexit)
            if self._thread is not None and self._queue is not None:
                self._queue.put(None)
                self._thread.join()
            try:
                if self._error is None:  # else the file ends in a torn record: left for the sequential reader
                    self._writer.add_metadata("reparto.outcome", {
                        str(k): utf8_text(v) if isinstance(v, str) else json.dumps(v, default=str) for k, v in outcome.items()})
                    self._writer.add_metadata("reparto.tick_index", {
                        "every": str(TICK_INDEX_EVERY), "ticks_ns": json.dumps(self._tick_index, separators=(",", ":"))})
                    self._writer.finish()
            except OSError as e:
                self._error = e
            finally:
                self._file.close()
        if self._error is not None:
            raise LogWriteError(describe_write_error(self._error, self.path)) from self._error


def _same_array(a: np.ndarray | None, b: np.ndarray) -> bool:
    return a is not None and a.shape == b.shape and np.array_equal(a, b)


def _route_key(route: Any) -> Any:
    if isinstance(route, np.ndarray):
        return ("nd", route.shape, route.tobytes())
    try:
        return tuple(route)
    except TypeError:
        return repr(route)


def _route_array(route: Any) -> np.ndarray | None:
    """A route (list of Pose2D, or Nx2/Nx3 array) as Nx3 (x, y, yaw); None
    for anything else (a mission may write any value under ``route``)."""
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
