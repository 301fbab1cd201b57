"""Reading a Reparto log back, without the simulator.

:class:`LogReader` opens a log and answers the questions replay and report
ask: the tree structure, the tick at a time or number, the blackboard at a
time, every tick in order, and the world channels decoded. A finished log
has an MCAP summary and index, and seeking reads only the chunks it needs
(a periodic full blackboard snapshot bounds how far back it reads; a tick
index in the metadata maps tick numbers to times). A log without a summary
(the writer was killed) is read once, sequentially, up to the last readable
record, with a warning; everything else works the same on it.

Every way a file can be wrong (missing, empty, a FIFO, not MCAP, another
program's MCAP, truncated before the first tick) raises
:class:`~reparto.framework.errors.InputError` with a one-line diagnostic.

Damage is read around, never a traceback: chunks are CRC-checked; a damaged
chunk in a finalized log switches the reader to reading the whole file
sequentially, and the sequential reader skips a damaged record by finding
the next intact chunk after it (a warning names the skipped bytes). When the
first chunk is lost with the channel records in it, a Reparto log's channel
ids are known from its format (:data:`~.schemas.CHANNELS` order). A record
that is intact for MCAP but not what Reparto writes (spoofed metadata, bad
JSON) is one ``InputError`` line (:func:`damage_as_input_error`).
"""

from __future__ import annotations

import bisect
import io
import json
import os
import struct
from collections import Counter
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from google.protobuf.message import DecodeError
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from ..errors import Diagnostic, InputError
from ..ticks import LogMessage, NodeInfo, NodeTick, TickRecord
from . import foxglove as fx
from .recorder import _PROTO_CLASSES
from .schemas import BY_TOPIC, CHANNELS, LIBRARY
from .values import from_json, loads

MCAP_MAGIC = b"\x89MCAP0\r\n"

_LEVEL_NAMES = {
    fx.Log.DEBUG: "DEBUG",
    fx.Log.INFO: "INFO",
    fx.Log.WARNING: "WARNING",
    fx.Log.ERROR: "ERROR",
    fx.Log.FATAL: "ERROR",
    fx.Log.UNKNOWN: "INFO",
}


_CHUNK_OPCODE = 0x06
_KNOWN_CHANNELS = {i + 1: ch.topic for i, ch in enumerate(CHANNELS)}
"""Channel ids as the recorder registers them (one per CHANNELS entry, from 1)."""


def _bad(path: str, msg: str) -> InputError:
    return InputError(Diagnostic(path, 1, 1, msg))


_DAMAGE = (ValueError, KeyError, TypeError, IndexError, AttributeError, McapError, DecodeError, struct.error)
"""What reading a damaged or spoofed record raises (JSON, UTF-8, CRC and
protobuf errors are ValueErrors or DecodeErrors; missing fields KeyErrors)."""


@contextmanager
def damage_as_input_error(path: str):
    """Turn an error from a record that is not what Reparto writes into one
    ``InputError`` line (exit 2) naming the log, never a traceback."""
    try:
        yield
    except InputError:
        raise
    except _DAMAGE as e:
        raise _bad(path, f"damaged or foreign record in the log ({type(e).__name__}: {e})") from None


@dataclass
class _Sequential:
    """Everything of a log read front to back (used when there is no summary)."""

    messages: list[tuple[str, int, int, bytes]] = field(default_factory=list)  # topic, ns, seq, data
    times: list[int] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    library: str = ""


class LogReader:
    """A Reparto MCAP log opened for reading. Use as a context manager or call close()."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        self.warnings: list[str] = []
        if not os.path.exists(self.path):
            raise _bad(self.path, "no such log file")
        if os.path.isdir(self.path):
            candidate = os.path.join(self.path, "log.mcap")
            if not os.path.isfile(candidate):
                raise _bad(self.path, "is a directory without a log.mcap")
            self.path = candidate
        if not os.path.isfile(self.path):
            raise _bad(self.path, "not a regular file (a FIFO, a device or a socket), not an MCAP log")
        size = os.path.getsize(self.path)
        if size == 0:
            raise _bad(self.path, "empty file, not an MCAP log")
        self._f = open(self.path, "rb")
        head = self._f.read(8)
        if head != MCAP_MAGIC:
            self._f.close()
            raise _bad(self.path, "not an MCAP file (bad magic bytes)")
        self._seq: _Sequential | None = None
        self._reader: SeekingReader | None = None
        self._channels: dict[int, Channel] = {}
        try:
            self._f.seek(0)
            self._reader = SeekingReader(self._f, validate_crcs=True)
            summary = self._reader.get_summary()
            if summary is None or not summary.chunk_indexes:
                raise ValueError("no summary")
            self._channels = dict(summary.channels)
            self._metadata = {m.name: dict(m.metadata) for m in self._reader.iter_metadata()}
            self._library = self._reader.get_header().library
        except Exception:  # noqa: BLE001 - any damage here means: read it sequentially
            self._reader = None
            self._read_sequentially(size)
        topics = {c.topic for c in self._channels.values()}
        if self._library.startswith(LIBRARY) and "/tree/ticks" not in topics:
            self.close()
            raise _bad(self.path, "log holds no ticks (truncated before its first chunk was written)")
        if "/tree/ticks" not in topics or not self._library.startswith(LIBRARY):
            self.close()
            raise _bad(
                self.path,
                f"not a Reparto log (written by {self._library or 'an unknown program'!r}, no /tree/ticks channel)",
            )
        self._size = size
        self._tick_index = self._read_tick_index()
        self._structures: list[tuple[int, list[NodeInfo]]] | None = None

    def _read_tick_index(self) -> list[tuple[int, int]]:
        idx = self._metadata.get("reparto.tick_index")
        if not idx:
            return []
        try:
            entries = [(int(t), int(ns)) for t, ns in json.loads(idx["ticks_ns"])]
        except (*_DAMAGE, OverflowError):
            self.warnings.append(
                f"{self.path}: warning: the tick index metadata is damaged; ticks are found by reading from the start"
            )
            return []
        return sorted(entries)

    def _read_sequentially(self, size: int) -> None:
        """Every readable record, front to back; a damaged stretch is skipped
        up to the next intact chunk (a warning each), a torn end ends it."""
        seq = _Sequential()
        found: list[tuple[int, int, int, bytes]] = []  # channel id, ns, seq, data
        pos, skip_magic = 0, False
        while True:
            self._f.seek(pos)
            good_until = pos
            try:
                for r in StreamReader(
                    self._f, skip_magic=skip_magic, validate_crcs=True, record_size_limit=size
                ).records:
                    if isinstance(r, Message):
                        found.append((r.channel_id, r.log_time, r.sequence, r.data))
                    elif isinstance(r, Channel):
                        self._channels[r.id] = r
                    elif isinstance(r, Metadata):
                        seq.metadata[r.name] = dict(r.metadata)
                    elif hasattr(r, "library") and hasattr(r, "profile"):
                        seq.library = r.library
                    good_until = self._f.tell()
                break
            except Exception as e:  # noqa: BLE001 - a torn or damaged record: look for the next chunk
                nxt = self._next_chunk(good_until + 1, size)
                if nxt is None:
                    self.warnings.append(
                        f"{self.path}: warning: log has no summary and ends in a damaged record near byte "
                        f"{good_until} of {size} ({type(e).__name__}); read everything before it "
                        f"(the writer was probably killed)"
                    )
                    break
                self.warnings.append(
                    f"{self.path}: warning: damaged records in bytes {good_until}..{nxt} of {size} skipped "
                    f"({type(e).__name__}); read everything around them"
                )
                pos, skip_magic = nxt, True
        if not self.warnings:
            self.warnings.append(f"{self.path}: warning: log has no summary or index; read sequentially")
        topics = {cid: ch.topic for cid, ch in self._channels.items()}
        if seq.library.startswith(LIBRARY):  # the channel records may have been in a lost chunk
            topics = {**_KNOWN_CHANNELS, **topics}
        for cid, ns, sq, data in found:
            topic = topics.get(cid)
            if topic is not None:
                seq.messages.append((topic, ns, sq, data))
        found_ids = {cid for cid, _ns, _sq, _data in found}
        for cid in (set(topics) - set(self._channels)) & found_ids:  # a lost channel record whose messages were found
            self._channels[cid] = Channel(id=cid, topic=topics[cid], message_encoding="", metadata={}, schema_id=0)
        seq.messages.sort(key=lambda m: m[1])  # stable: keeps file order within one time
        seq.times = [m[1] for m in seq.messages]
        self._seq = seq
        self._metadata = seq.metadata
        self._library = seq.library

    def _next_chunk(self, start: int, size: int) -> int | None:
        """Offset of the first intact (parsable, CRC-valid) chunk record at
        or after ``start``, or None."""
        block = 1 << 20
        pos = start
        while pos < size:
            self._f.seek(pos)
            data = self._f.read(block + 9)
            i = data.find(bytes([_CHUNK_OPCODE]))
            while i >= 0 and i + 9 <= len(data):
                (length,) = struct.unpack_from("<Q", data, i + 1)
                at = pos + i
                if at + 9 + length <= size and self._chunk_ok(at, length):
                    return at
                i = data.find(bytes([_CHUNK_OPCODE]), i + 1)
            pos += block
        return None

    def _chunk_ok(self, at: int, length: int) -> bool:
        self._f.seek(at + 9)
        body = self._f.read(length)
        try:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
            breakup_chunk(chunk, validate_crc=True)
            return chunk.uncompressed_crc != 0  # a CRC was checked: not a chance match
        except Exception:  # noqa: BLE001 - not a chunk here
            return False

    def _fall_back_to_sequential(self, error: BaseException) -> None:
        """A chunk of an indexed log is damaged: read the whole file front to
        back, around the damage, from now on."""
        self.warnings.append(
            f"{self.path}: warning: a chunk of the log is damaged ({type(error).__name__}: "
            f"{error}); reading the file sequentially around the damage"
        )
        self._reader = None
        metadata = self._metadata
        self._read_sequentially(self._size)
        self._metadata = {**self._metadata, **metadata}

    # ------------------------------------------------------------ plumbing
    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def indexed(self) -> bool:
        """Whether the file was finalized (has a summary and index)."""
        return self._reader is not None

    def raw(
        self, topics: str | Iterable[str], start_ns: int | None = None, end_ns: int | None = None, reverse: bool = False
    ) -> Iterator[tuple[str, int, int, bytes]]:
        """(topic, log time ns, sequence, data) of messages in [start_ns, end_ns], by time."""
        topics = [topics] if isinstance(topics, str) else list(topics)
        given: Counter = Counter()
        if self._reader is not None:
            try:
                for m in self._indexed_raw(topics, start_ns, end_ns, reverse):
                    given[m[:3]] += 1
                    yield m
                return
            except Exception as e:  # noqa: BLE001 - CRC, zstd, a torn record: read around it
                self._fall_back_to_sequential(e)
        seq = self._seq
        assert seq is not None
        lo = 0 if start_ns is None else bisect.bisect_left(seq.times, start_ns)
        hi = len(seq.times) if end_ns is None else bisect.bisect_right(seq.times, end_ns)
        wanted = set(topics)
        rng = range(hi - 1, lo - 1, -1) if reverse else range(lo, hi)
        for i in rng:
            m = seq.messages[i]
            if m[0] in wanted:
                key = m[:3]
                if given[key]:  # already given before the fall-back
                    given[key] -= 1
                    continue
                yield m

    def _indexed_raw(
        self, topics: list[str], start_ns: int | None, end_ns: int | None, reverse: bool
    ) -> Iterator[tuple[str, int, int, bytes]]:
        """:meth:`raw` of a finalized log, through its index (CRC-checked).
        Any error it raises (CRC, zstd, a torn record) makes :meth:`raw`
        fall back to the sequential reading, which goes on after the
        messages already given: a subclass may read the index its own way."""
        assert self._reader is not None
        it = self._reader.iter_messages(
            topics=topics, starting_at=start_ns, ending_at=end_ns, log_time_order=True, reverse=reverse
        )
        for _schema, ch, m in it:
            yield ch.topic, m.log_time, m.sequence, m.data

    def decoded(
        self, topic: str, start_ns: int | None = None, end_ns: int | None = None
    ) -> Iterator[tuple[float, Any]]:
        """(t_s, message) of one channel: JSON as dicts, protobuf as Foxglove message objects."""
        ch = BY_TOPIC[topic]
        cls = _PROTO_CLASSES.get(ch.schema)
        for _t, ns, _s, data in self.raw(topic, start_ns, end_ns):
            yield ns * 1e-9, (loads(data) if cls is None else cls.FromString(data))

    # ------------------------------------------------------------- answers
    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        return self._metadata

    @property
    def run_info(self) -> dict[str, str]:
        return self._metadata.get("reparto.run", {})

    @property
    def outcome(self) -> dict[str, str] | None:
        """The outcome close() recorded, or None when the writer never closed."""
        return self._metadata.get("reparto.outcome")

    def structures(self) -> list[tuple[int, list[NodeInfo]]]:
        """Every /tree/structure message: (log time ns, nodes)."""
        if self._structures is None:
            self._structures = [(ns, _nodes(loads(d))) for _t, ns, _s, d in self.raw("/tree/structure")]
            if not self._structures:
                raise _bad(
                    self.path, "log holds no tree structure (cut before its first chunk, or that chunk is damaged)"
                )
        return self._structures

    def structure_at(self, t_s: float | None = None) -> list[NodeInfo]:
        """The tree as it was at ``t_s`` (the latest structure not after it)."""
        s = self.structures()
        if t_s is None:
            return s[-1][1]
        ns = fx.time_ns(t_s)
        best = s[0][1]
        for when, nodes in s:
            if when <= ns:
                best = nodes
        return best

    def ticks(self) -> Iterator[TickRecord]:
        """Every tick in order, with its blackboard writes and messages."""
        pending: dict[str, Any] | None = None
        bb: dict[str, Any] = {}
        msgs: list[LogMessage] = []
        for topic, _ns, _seq, data in self.raw(("/tree/ticks", "/blackboard", "/log")):
            if topic == "/tree/ticks":
                if pending is not None:
                    yield _tick(pending, bb, msgs)
                pending, bb, msgs = loads(data), {}, []
            elif topic == "/blackboard":
                bb = from_json(loads(data)["values"])
            else:
                msgs.append(_log_message(data))
        if pending is not None:
            yield _tick(pending, bb, msgs)

    def tick(self, n: int) -> TickRecord:
        """Tick number ``n`` (InputError when the log has no such tick)."""
        start_ns = None
        if self._tick_index:
            i = bisect.bisect_right([e[0] for e in self._tick_index], n) - 1
            if i >= 0:
                start_ns = self._tick_index[i][1]
        for _t, ns, _s, data in self.raw("/tree/ticks", start_ns):
            body = loads(data)
            if body["tick"] == n:
                return self._complete(body, ns)
            if body["tick"] > n:
                break
        raise _bad(self.path, f"log has no tick {n} (ticks {self.first_tick()}..{self.last_tick()})")

    def tick_at(self, t_s: float) -> TickRecord:
        """The last tick at or before ``t_s`` seconds (the first tick if ``t_s`` is earlier)."""
        for _t, ns, _s, data in self.raw("/tree/ticks", None, fx.time_ns(t_s), reverse=True):
            return self._complete(loads(data), ns)
        for _t, ns, _s, data in self.raw("/tree/ticks"):
            return self._complete(loads(data), ns)
        raise _bad(self.path, "log holds no ticks (truncated before the first chunk was written?)")

    def _complete(self, body: dict, ns: int) -> TickRecord:
        bb: dict[str, Any] = {}
        msgs = []
        for topic, _ns, _seq, data in self.raw(("/blackboard", "/log"), ns, ns):
            if topic == "/blackboard":
                b = loads(data)
                if b["tick"] == body["tick"]:
                    bb = from_json(b["values"])
            else:
                msgs.append(_log_message(data))
        return _tick(body, bb, msgs)

    def blackboard_at(self, t_s: float) -> dict[str, Any]:
        """The whole blackboard after the last tick at or before ``t_s``."""
        ns = fx.time_ns(t_s)
        values: dict[str, Any] = {}
        since = None
        for _t, sns, _s, data in self.raw("/blackboard/snapshot", None, ns, reverse=True):
            values = loads(data)["values"]
            since = sns + 1
            break
        for _t, _ns, _s, data in self.raw("/blackboard", since, ns):
            values.update(loads(data)["values"])
        return {k: from_json(v) for k, v in sorted(values.items())}

    def first_tick(self) -> int | None:
        for _t, _ns, _s, data in self.raw("/tree/ticks"):
            return loads(data)["tick"]
        return None

    def last_tick(self) -> int | None:
        for _t, _ns, _s, data in self.raw("/tree/ticks", reverse=True):
            return loads(data)["tick"]
        return None


def open_log(path: str | os.PathLike) -> LogReader:
    """Open a log for reading; InputError if it is not a readable Reparto log."""
    return LogReader(path)


def _nodes(body: dict) -> list[NodeInfo]:
    return [
        NodeInfo(
            id=n["id"],
            name=n["name"],
            kind=n["kind"],
            parent=n["parent"],
            children=tuple(n["children"]),
            skill=n.get("skill"),
            params=from_json(n.get("params", {})),
            source=n.get("source", ""),
            ports=_ports(n.get("ports")),
            kinds=_ports(n.get("kinds")),
        )
        for n in body["nodes"]
    ]


def _ports(value) -> dict[str, str]:
    """A node's remapped ports (or its written keys' kinds); anything but a
    mapping of strings (an older or a spoofed log) reads as none."""
    if not isinstance(value, dict):
        return {}
    return {k: v for k, v in value.items() if isinstance(k, str) and isinstance(v, str)}


def _tick(body: dict, bb: dict, msgs: list) -> TickRecord:
    return TickRecord(
        tick=body["tick"],
        t_s=body["t_s"],
        root_status=body["root_status"],
        nodes=tuple(NodeTick(n["id"], n["status"], n.get("feedback", "")) for n in body["nodes"]),
        blackboard=bb,
        messages=tuple(msgs),
    )


def _log_message(data: bytes) -> LogMessage:
    m = fx.Log.FromString(data)
    return LogMessage(level=_LEVEL_NAMES.get(m.level, "INFO"), source=m.name, text=m.message)


__all__ = ["LogReader", "open_log", "Schema"]
