"""The MCAP recorder: every tick of a mission, and the robot's world, into one file.

A recorder is a :class:`~reparto.framework.observer.TickObserver` of the
runner (``on_structure`` / ``on_tick`` / ``on_close``). Written directly
(a test feeding recorded ticks, a benchmark), the same calls are
:meth:`~McapRecorder.write_structure` once (and again if the tree changes),
:meth:`~McapRecorder.write_tick` after every tick and
:meth:`~McapRecorder.close` exactly when the run ends (idempotent; safe to
call from a signal handler or a ``finally``). Channels and rates are the
table in :mod:`.schemas`; docs/log-format.md describes them.

Why it is shaped like this:

* write_tick is on the tick's critical path, so it only *selects* what the
  log writes (:class:`~.selection.TickSelector`: the scan when its stamp
  changed, the route when it changed, particles at most ``particles_hz``,
  transforms at most ``tf_hz``) and, with ``threaded=True``, hands that
  selection to a writer thread that encodes it (:class:`LogWriter`:
  Foxglove protobufs, JSON, MCAP framing, zstd). The
  :class:`~.process.ProcessRecorder` runs the same two halves in two
  processes, so both write the same bytes. bench/log_recording.py measures
  the modes.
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
import threading
import weakref
from collections.abc import Mapping, Sequence
from typing import Any

from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema

from ..errors import LogWriteError, describe_write_error
from ..observer import TickObserver
from ..robot import RobotFrames
from ..ticks import NodeInfo, Telemetry, TickRecord
from ..world import SiteInfo
from . import foxglove as fx
from .encoder import TICK_INDEX_EVERY, TickEncoder
from .schemas import CHANNELS, FORMAT_VERSION, LIBRARY, PROFILE, schema_bytes
from .selection import LoggedTick, TickSelector
from .values import dumps, to_json, utf8_text

_PROTO_CLASSES: dict[str, Any] = {
    "foxglove.Grid": fx.Grid,
    "foxglove.FrameTransforms": fx.FrameTransforms,
    "foxglove.PoseInFrame": fx.PoseInFrame,
    "foxglove.PosesInFrame": fx.PosesInFrame,
    "foxglove.LaserScan": fx.FgLaserScan,
    "foxglove.CompressedImage": fx.CompressedImage,
    "foxglove.JointStates": fx.FgJointStates,
    "foxglove.Log": fx.Log,
    "foxglove.SceneUpdate": fx.SceneUpdate,
    "foxglove.CameraCalibration": fx.CameraCalibration,
}


class _UnbufferedFile:
    """A write-only file with no user-space buffer: each write reaches the OS,
    so a SIGKILL loses only the chunk being built, never a written one.
    (Deliberately not an ``io.RawIOBase``: the MCAP writer would wrap that in
    a BufferedWriter.)"""

    def __init__(self, path: str):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, b) -> int:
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


class LogWriter:
    """The encoding half: :class:`~.selection.LoggedTick` s into one MCAP file.

    Opens the file, writes the channels, the metadata, the map and the 3D
    scene at once; :meth:`write_tick` encodes one selected tick; :meth:`finish`
    writes the outcome, the seek index and the summary. Not thread-safe: one
    caller (the recorder's writer thread, or the log process).

    ``scene``: the :class:`~reparto.framework.scene.Scene` (walls, furniture,
    tables, parcels, events) drawn on ``/scene``; ``robot_urdf``: the
    robot's URDF, drawn on ``/robot/model`` (both optional);
    ``robot_frames``: the names of the robot's frames on /tf (its
    description's; default: :func:`~.frames.robot_frames`).
    """

    def __init__(
        self,
        path: str,
        metadata: Mapping[str, Any],
        site: SiteInfo | None = None,
        *,
        scene=None,
        robot_urdf: str | os.PathLike | None = None,
        robot_frames: RobotFrames | None = None,
        chunk_size: int = 512 * 1024,
        jpeg_quality: int = 85,
        defer_world: bool = False,
    ):
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self._file = _UnbufferedFile(path)
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)  # type: ignore[arg-type]  # raw on purpose
        self._writer.start(profile=PROFILE, library=f"{LIBRARY} reparto")
        self._ids: dict[str, int] = {}
        for ch in CHANNELS:
            if ch.encoding == "json":
                sid = self._writer.register_schema(ch.schema, "jsonschema", schema_bytes(ch.schema))
            else:
                sid = register_schema(self._writer, _PROTO_CLASSES[ch.schema])
            self._ids[ch.topic] = self._writer.register_channel(ch.topic, ch.encoding, sid)
        self._writer.add_metadata("reparto.format", {"version": FORMAT_VERSION})
        self._writer.add_metadata(
            "reparto.run",
            {
                utf8_text(str(k)): utf8_text(v) if isinstance(v, str) else json.dumps(v, sort_keys=True, default=str)
                for k, v in metadata.items()
            },
        )
        self._writer.add_metadata(
            "reparto.time",
            {
                "log_time": "mission time since the mission's start, counted from the Unix epoch (1970-01-01T00:00:00Z)",
                "wall_clock_start_utc": utf8_text(str(metadata.get("wall_clock_start_utc", "not recorded"))),
            },
        )
        if site is not None:
            self._writer.add_metadata(
                "reparto.site",
                {
                    "site": dumps(
                        to_json(
                            {
                                "locations": site.locations,
                                "tables": site.tables,
                                "marker_length_m": site.marker_length_m,
                                "parcel_size_m": site.parcel_size_m,
                            }
                        )
                    ).decode()
                },
            )
        self.failed = False
        """True after a write failed: the file then ends in a torn record and
        :meth:`finish` only closes it (left for the sequential reader)."""
        self._enc = TickEncoder(
            self._add, site, scene=scene, robot_urdf=robot_urdf, robot_frames=robot_frames, jpeg_quality=jpeg_quality
        )
        if not defer_world:
            self.write_world()

    def write_world(self) -> None:
        """The map, the 3D scene and the robot model (at once, unless the
        writer was made with ``defer_world``: the log process answers
        "ready" first, so building them overlaps the mission's start)."""
        self._enc.start()

    def write_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        self._enc.structure(nodes, t_s)

    def write_tick(self, lt: LoggedTick) -> None:
        self._enc.tick(lt)

    def finish(self, outcome: Mapping[str, Any]) -> None:
        """Outcome, seek index, summary; closes the file. Raises the OSError
        of a failed write (and sets :attr:`failed`)."""
        try:
            if not self.failed:
                self._writer.add_metadata(
                    "reparto.outcome",
                    {
                        str(k): utf8_text(v) if isinstance(v, str) else json.dumps(v, default=str)
                        for k, v in outcome.items()
                    },
                )
                self._writer.add_metadata(
                    "reparto.tick_index",
                    {
                        "every": str(TICK_INDEX_EVERY),
                        "ticks_ns": json.dumps(self._enc.tick_index, separators=(",", ":")),
                    },
                )
                self._writer.finish()
        except OSError:
            self.failed = True
            raise
        finally:
            self._file.close()

    def _add(self, topic: str, ns: int, data: bytes, seq: int = 0) -> None:
        self._writer.add_message(self._ids[topic], ns, data, ns, seq)


class McapRecorder(TickObserver):
    """Writes one run's log. See the module docstring for the call protocol.

    ``metadata``: the run's facts (mission text, scene, seed, versions,
    command line), stored as the MCAP metadata record ``reparto.run``;
    ``site``: the map and named places, stored as /map and ``reparto.site``;
    ``scene``, ``robot_urdf`` and ``robot_frames``: the 3D scene and robot (see :class:`LogWriter`).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        metadata: Mapping[str, Any],
        site: SiteInfo | None = None,
        *,
        threaded: bool = True,
        scene=None,
        robot_urdf: str | os.PathLike | None = None,
        robot_frames: RobotFrames | None = None,
        chunk_size: int = 512 * 1024,
        particles_hz: float = 2.0,
        max_particles: int = 200,
        tf_hz: float = 10.0,
        snapshot_period_s: float = 5.0,
        jpeg_quality: int = 85,
    ):
        self.path = os.fspath(path)
        self._sink = LogWriter(
            self.path,
            metadata,
            site,
            scene=scene,
            robot_urdf=robot_urdf,
            robot_frames=robot_frames,
            chunk_size=chunk_size,
            jpeg_quality=jpeg_quality,
        )
        self._select = TickSelector(
            robot_frames=robot_frames,
            particles_hz=particles_hz,
            max_particles=max_particles,
            tf_hz=tf_hz,
            snapshot_period_s=snapshot_period_s,
        )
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

        def close_at_exit() -> None:
            if (r := ref()) is not None:
                r.close({"status": "INTERRUPTED", "reason": "process exited without closing the log"})

        self._atexit = close_at_exit
        atexit.register(self._atexit)

    # ------------------------------------------------------------------ API
    def write_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        """The tree as built (again whenever it changes)."""
        self._select.structure(nodes)
        self._submit(("structure", list(nodes), float(t_s)))

    def write_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        """One tick: the tree, the blackboard writes, and the world channels that changed."""
        if self._closed:
            return
        self._busy = True
        try:
            self._submit(self._select(record, telemetry, blackboard))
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

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close({"status": "INTERRUPTED", "reason": "recorder left without an outcome"})
        elif issubclass(exc_type, KeyboardInterrupt):
            self.close({"status": "INTERRUPTED", "reason": "KeyboardInterrupt"})
        else:
            self.close({"status": "ERROR", "reason": f"{exc_type.__name__}: {exc}"})

    # -------------------------------------------------------------- writing
    def _submit(self, item) -> None:
        if self._error is not None:
            raise LogWriteError(describe_write_error(self._error, self.path)) from self._error
        if self._queue is not None:
            self._queue.put(item)
        else:
            try:
                self._write(item)
            except OSError as e:
                self._error = e
                raise LogWriteError(describe_write_error(e, self.path)) from e

    def _write(self, item) -> None:
        try:
            if isinstance(item, LoggedTick):
                self._sink.write_tick(item)
            else:
                self._sink.write_structure(item[1], item[2])
        except OSError:
            self._sink.failed = True
            raise

    def _drain(self) -> None:
        q = self._queue
        assert q is not None
        while True:
            item = q.get()
            if item is None:
                return
            if self._error is None:
                try:
                    self._write(item)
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
                self._sink.finish(outcome)
            except OSError as e:
                self._error = self._error or e
        if self._error is not None:
            raise LogWriteError(describe_write_error(self._error, self.path)) from self._error
