"""A written log as the page's source: every answer read through the MCAP index.

Opening reads the summary, the metadata, the structure and the first and
last tick, never the whole file, so a one-hour log opens as fast as a
one-minute one. A state (one tick and the world around it) reads the
chunks around that time: the tick through the log's tick index, the
blackboard from the nearest snapshot, the world channels in one pass over
the last second (``WINDOW_S``: transforms have a keyframe every second, the
laser runs at 10 Hz) and, for a channel that was quiet that long (a resting
robot, a route planned minutes ago), a reverse search that skips chunks
without it. Only the timeline reads every tick, on its own reader in the
background, after the first state has been drawn.
"""

from __future__ import annotations

import math
import struct
import threading
import zlib
from collections import OrderedDict
from collections.abc import Iterator
from typing import Any

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import Chunk

from ..errors import InputError
from ..log import foxglove as fx
from ..log.reader import LogReader, damage_as_input_error
from ..log.values import from_json, loads
from ..world import Pose2D
from . import model

WINDOW_S = 1.05
"""The world channels are read over this much time before the state's tick."""
CAMERA_MAX_AGE_S = 3.0
"""A camera frame older than this is not shown with a state."""
_WORLD_TOPICS = (
    "/robot/pose",
    "/robot/pose_true",
    "/particles",
    "/scan",
    "/route",
    "/map/obstacles",
    "/tf",
    "/camera/wrist",
)
_QUIET_TOPICS = ("/robot/pose", "/robot/pose_true", "/route", "/map/obstacles")
"""Channels whose last message may be long before the state (searched back for)."""


CACHED_CHUNKS = 48
"""Decompressed chunks kept (about 24 MiB at 512 KiB a chunk): a state and
its neighbours read the same few chunks."""
_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")
_MESSAGE_HEAD = struct.Struct("<BQH")
"""A Message record's opcode, length and channel id."""
_MESSAGE_OPCODE = 0x05


class CachedReader(LogReader):
    """A :class:`LogReader` whose indexed reads use the MCAP message index.

    The mcap reader decompresses a whole chunk and parses every record in
    it, in Python, for each query; one state of the page asks a dozen
    questions, mostly of the same one or two chunks. Here a chunk is
    decompressed once (kept in an LRU of ``CACHED_CHUNKS``), each channel's
    message index (time and offset of every message, in the file's
    summary section) is read once, and a query slices out just the
    messages in its time range. Same answers as :meth:`LogReader.raw`
    (tested); a log without an index, or with a compression other than
    zstd or none, is read by the base class.

    Damage is found as the base class finds it: each chunk's CRC is
    checked when it is decompressed, each message's record is checked
    against its index entry, and anything wrong (CRC, zstd, a torn record)
    makes :meth:`LogReader.raw` read the file sequentially around the
    damage from then on, with a warning (:attr:`LogReader.warnings`).
    """

    def __init__(self, path: str, chunks: int = CACHED_CHUNKS):
        super().__init__(path)
        self._data: OrderedDict[int, bytes] = OrderedDict()
        self._indexes: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        self._max_chunks = chunks
        self.chunks_read = 0
        """Chunks decompressed so far (tests check a seek reads few)."""

    def _indexed_raw(
        self, topics: list[str], start_ns: int | None, end_ns: int | None, reverse: bool
    ) -> Iterator[tuple[str, int, int, bytes]]:
        assert self._reader is not None
        summary = self._reader.get_summary()
        assert summary is not None  # the base class opened the log through it
        wanted = set(topics)
        ids = {cid: c.topic for cid, c in summary.channels.items() if c.topic in wanted}
        lo = 0 if start_ns is None else max(0, start_ns)
        hi = (1 << 64) - 1 if end_ns is None else end_ns
        if hi < lo:
            return
        chunks = [
            ci
            for ci in summary.chunk_indexes
            if ci.message_end_time >= lo
            and ci.message_start_time <= hi
            and any(cid in ci.message_index_offsets for cid in ids)
        ]
        if any(ci.compression not in ("zstd", "") for ci in chunks):
            yield from super()._indexed_raw(topics, start_ns, end_ns, reverse)
            return
        chunks.sort(
            key=(lambda c: (c.message_end_time, c.chunk_start_offset))
            if reverse
            else (lambda c: (c.message_start_time, c.chunk_start_offset)),
            reverse=reverse,
        )
        lo_a, hi_a = np.uint64(lo), np.uint64(hi)
        for ci in chunks:
            parts = []
            for cid in ids:
                if cid in ci.message_index_offsets:
                    times, offs = self._index(ci, cid)
                    a, b = np.searchsorted(times, lo_a, "left"), np.searchsorted(times, hi_a, "right")
                    if b > a:
                        parts.append((times[a:b], offs[a:b], np.full(b - a, cid, dtype=np.int64)))
            if not parts:
                continue
            times, offs, cids = (
                parts[0] if len(parts) == 1 else (np.concatenate([p[k] for p in parts]) for k in range(3))
            )
            if len(parts) > 1:  # by time, then file order (a tick before its blackboard writes)
                order = np.lexsort((offs, times))
                times, offs, cids = times[order], offs[order], cids[order]
            data = self._chunk_data(ci)
            for k in range(len(times) - 1, -1, -1) if reverse else range(len(times)):
                off = int(offs[k])  # a Message record: opcode, length, channel, sequence, log and publish time, data
                opcode, length, cid = _MESSAGE_HEAD.unpack_from(data, off)
                if opcode != _MESSAGE_OPCODE or cid != cids[k] or _U64.unpack_from(data, off + 15)[0] != times[k]:
                    raise McapError(f"chunk at byte {ci.chunk_start_offset}: its message index does not match it")
                yield (
                    ids[int(cids[k])],
                    int(times[k]),
                    _U32.unpack_from(data, off + 11)[0],
                    data[off + 31 : off + 9 + length],
                )

    def _index(self, ci, cid: int) -> tuple[np.ndarray, np.ndarray]:
        """One channel's (log times, offsets in the chunk) in one chunk, by time."""
        key = (ci.chunk_start_offset, cid)
        hit = self._indexes.get(key)
        if hit is None:
            self._f.seek(ci.message_index_offsets[cid])
            head = self._f.read(9)
            body = self._f.read(_U64.unpack_from(head, 1)[0])
            n = _U32.unpack_from(body, 2)[0] // 16
            pairs = np.frombuffer(body, dtype="<u8", count=2 * n, offset=6).reshape(n, 2)
            order = np.lexsort((pairs[:, 1], pairs[:, 0]))
            hit = (np.ascontiguousarray(pairs[order, 0]), np.ascontiguousarray(pairs[order, 1]))
            self._indexes[key] = hit
        return hit

    def _chunk_data(self, ci) -> bytes:
        key = ci.chunk_start_offset
        data = self._data.get(key)
        if data is not None:
            self._data.move_to_end(key)
            return data
        self._f.seek(ci.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(self._f))
        data = (
            zstandard.decompress(chunk.data, chunk.uncompressed_size)
            if chunk.compression == "zstd"
            else bytes(chunk.data)
        )
        if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
            raise McapError(f"chunk at byte {key}: CRC mismatch")  # the reader falls back to sequential
        self.chunks_read += 1
        self._data[key] = data
        if len(self._data) > self._max_chunks:
            self._data.popitem(last=False)
        return data


class LogSource:
    """A finished (or damaged, or still growing) Reparto log, opened for the page.

    Raises :class:`~reparto.framework.errors.InputError` for a file that is
    not a readable Reparto log. Thread-safe: requests come from a pool."""

    live = False

    def __init__(self, path: str):
        self.reader = CachedReader(path)
        self.path = self.reader.path
        self._lock = threading.Lock()
        self._timeline: dict[str, Any] | None = None
        self._timeline_lock = threading.Lock()
        r = self.reader
        self.nodes = r.structure_at()
        self.first_tick = r.first_tick() or 0
        self.last_tick = r.last_tick() or 0
        first, last = r.tick(self.first_tick), r.tick(self.last_tick)
        self.t0, self.t1 = first.t_s, last.t_s
        self.dt_s = (
            (self.t1 - self.t0) / (self.last_tick - self.first_tick) if self.last_tick > self.first_tick else 0.05
        )
        site = r.metadata.get("reparto.site")
        self._site = from_json(loads(site["site"].encode())) if site and "site" in site else None
        grid = None
        for _t, g in r.decoded("/map"):
            grid = fx.grid_cells(g)
            break
        self._grid = grid
        self._map_png = model.map_png(grid[0]) if grid is not None else None
        self.has_camera = self._has("/camera/wrist")
        self.footprint = model.footprint(update for _t, update in r.decoded("/robot/model"))

    def _has(self, topic: str) -> bool:
        summary = self.reader._reader.get_summary() if self.reader._reader is not None else None
        if summary is not None and summary.statistics is not None:
            ids = [cid for cid, c in summary.channels.items() if c.topic == topic]
            return any(summary.statistics.channel_message_counts.get(cid, 0) for cid in ids)
        return any(True for _ in self.reader.raw(topic))

    def close(self) -> None:
        self.reader.close()

    # ------------------------------------------------------------- answers
    def meta(self) -> dict[str, Any]:
        r = self.reader
        info = r.run_info
        return {
            "source": "log",
            "live": False,
            "running": False,
            "path": self.path,
            "mission": info.get("mission_name", ""),
            "seed": info.get("seed", ""),
            "outcome": r.outcome,
            "warnings": self.warnings,
            "indexed": r.indexed,
            "nodes": [model.node_json(n) for n in self.nodes],
            "ticks": self.last_tick - self.first_tick + 1,
            "first_tick": self.first_tick,
            "last_tick": self.last_tick,
            "t0": self.t0,
            "t1": self.t1,
            "dt_s": self.dt_s,
            "site": model.site_json(self._site, self._grid),
            "has_camera": self.has_camera,
            "footprint": self.footprint,
        }

    def map_png(self) -> bytes | None:
        return self._map_png

    def tick_near(self, t_s: float) -> int:
        """The tick at or before ``t_s`` (clamped to the log)."""
        n = self.first_tick + int(round((t_s - self.t0) / self.dt_s + 1e-6)) if self.dt_s > 0 else self.first_tick
        return max(self.first_tick, min(self.last_tick, n))

    def state(self, tick: int) -> dict[str, Any]:
        """The tick, the whole blackboard after it, and the world at its time
        (a tick lost to damage: the last one before it that could be read)."""
        tick = max(self.first_tick, min(self.last_tick, int(tick)))
        with self._lock, damage_as_input_error(self.path):
            try:
                rec = self.reader.tick(tick)
            except InputError:
                if not self.reader.warnings:
                    raise
                # the tick was in a damaged stretch: the last one read before it
                rec = self.reader.tick_at(self.t0 + (tick - self.first_tick) * self.dt_s)
            bb = self.reader.blackboard_at(rec.t_s)
            world, camera_t = self._world(rec.t_s)
        out = model.tick_json(rec)
        out.update(blackboard=model.blackboard_json(bb), world=world, camera_t=camera_t, warnings=self.warnings)
        return out

    @property
    def warnings(self) -> list[str]:
        """The reader's warnings so far: damage found by a later read (a
        chunk whose CRC fails) adds one, and the page and the terminal show it."""
        return list(self.reader.warnings)

    def _world(self, t_s: float) -> tuple[dict[str, Any], float | None]:
        r = self.reader
        ns = fx.time_ns(t_s)
        lo = max(0, ns - int(WINDOW_S * 1e9))
        latest: dict[str, tuple[int, bytes]] = {}
        tf: dict[str, tuple[str, Any]] = {}
        for topic, mns, _seq, data in r.raw(_WORLD_TOPICS, lo, ns):
            if topic == "/tf":
                for x in fx.FrameTransforms.FromString(data).transforms:
                    tf[x.child_frame_id] = (x.parent_frame_id, x)
            else:
                latest[topic] = (mns, data)
        for topic in _QUIET_TOPICS:
            if topic not in latest:
                for _t, mns, _s, data in r.raw(topic, None, lo, reverse=True):
                    latest[topic] = (mns, data)
                    break

        def decoded(topic, cls):
            return cls.FromString(latest[topic][1]) if topic in latest else None

        est, truth = decoded("/robot/pose", fx.PoseInFrame), decoded("/robot/pose_true", fx.PoseInFrame)
        scan = decoded("/scan", fx.FgLaserScan)
        laser = tf.get(scan.frame_id) if scan is not None else None  # the scan names its frame, the laser's
        T_base_laser = _planar(laser[1]) if laser else None
        parts = decoded("/particles", fx.PosesInFrame)
        route = decoded("/route", fx.PosesInFrame)
        world = {
            "est": model.pose(fx.pose_from_msg(est)) if est is not None else None,
            "truth": model.pose(fx.pose_from_msg(truth)) if truth is not None else None,
            "particles": [[round(p.position.x, 3), round(p.position.y, 3)] for p in parts.poses][: model.MAX_PARTICLES]
            if parts is not None
            else None,
            "scan": _scan(scan, T_base_laser) if scan is not None else None,
            "route": [[round(p.position.x, 3), round(p.position.y, 3)] for p in route.poses][: model.MAX_ROUTE_POINTS]
            if route is not None
            else None,
            "obstacles": _obstacles(decoded("/map/obstacles", fx.SceneUpdate)),
            "objects": {
                name: [round(x.translation.x, 3), round(x.translation.y, 3)]
                for name, (parent, x) in sorted(tf.items())
                if parent == fx.WORLD and name.startswith("parcel")
            },
        }
        cam = latest.get("/camera/wrist")
        if cam is None:
            for _t, mns, _s, data in r.raw("/camera/wrist", max(0, ns - int(CAMERA_MAX_AGE_S * 1e9)), lo, reverse=True):
                cam = (mns, data)
                break
        camera_t = cam[0] * 1e-9 if cam is not None and t_s - cam[0] * 1e-9 <= CAMERA_MAX_AGE_S else None
        return world, camera_t

    def camera(self, t_s: float) -> bytes | None:
        """The JPEG of the last wrist-camera frame at or before ``t_s``."""
        ns = fx.time_ns(t_s)
        with self._lock, damage_as_input_error(self.path):
            for _t, _mns, _s, data in self.reader.raw(
                "/camera/wrist", max(0, ns - int(CAMERA_MAX_AGE_S * 1e9)), ns, reverse=True
            ):
                return bytes(fx.CompressedImage.FromString(data).data)
        return None

    def timeline(self) -> dict[str, Any]:
        """Bars and markers over the whole log, read once. A long log is read
        in a child process (every tick is decoded: ~12 s for an hour here),
        so the page's seeks are not slowed by it."""
        with self._timeline_lock:
            if self._timeline is None:
                if self.last_tick - self.first_tick < IN_PROCESS_TICKS:
                    self._timeline = timeline_of(self.path)
                else:
                    import multiprocessing
                    from concurrent.futures import ProcessPoolExecutor

                    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
                        self._timeline = pool.submit(timeline_of, self.path).result()
            return self._timeline


IN_PROCESS_TICKS = 20_000
"""Logs with fewer ticks get their timeline read in the server's process."""


def timeline_of(path: str) -> dict[str, Any]:
    """The timeline of the log at ``path`` (every tick, in order)."""
    with LogReader(path) as r, damage_as_input_error(path):
        tl = model.Timeline(r.structure_at())
        for t in r.ticks():
            tl.add(t)
        for _t, event in r.decoded("/events"):  # none in a log older than the channel
            tl.add_event(event)
    return tl.json()


def _obstacles(update) -> list[list[float]] | None:
    """The recorded obstacle points of a /map/obstacles message (its cubes'
    centres; the recorder already chose which key of kind ``recorded_obstacles``)."""
    if update is None:
        return None
    pts = [(c.pose.position.x, c.pose.position.y) for e in update.entities for c in e.cubes]
    return model.points(pts, model.MAX_OBSTACLES)


def _planar(x) -> Pose2D:
    q = x.rotation
    return Pose2D(x.translation.x, x.translation.y, 2.0 * math.atan2(q.z, q.w))


def _scan(s, T_base_laser: Pose2D | None) -> dict[str, Any]:
    n = len(s.ranges)
    inc = (s.end_angle - s.start_angle) / (n - 1) if n > 1 else 0.0
    return model.scan_json(
        s.timestamp.seconds + s.timestamp.nanos * 1e-9, s.start_angle, inc, list(s.ranges), T_base_laser
    )
