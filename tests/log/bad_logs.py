"""The corpus of bad logs, generated from the scripted delivery's log: each
entry damages or spoofs a copy in one way, as disks, killed writers and
hostile files do. ``BAD_LOGS`` maps a name to (maker, expectation): an
expectation ``("read", text)`` means the log is read around the damage with
a warning holding ``text``; ``("refused", text)`` one error line holding it
(or one of its ``|``-separated parts),
exit code 2; ``("either", text)``: a command that needs the damaged part
refuses, one that does not reads. Never a traceback
(tests/log/test_damaged_logs.py)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer
from reparto.framework.log.schemas import LIBRARY, PROFILE


def _chunks(path: Path) -> list:
    with open(path, "rb") as f:
        return sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)


def _smash(path: Path, offset: int, n: int = 64) -> None:
    with open(path, "r+b") as f:
        f.seek(offset)
        f.write(b"\xff" * n)


def chunk_damaged_mid_file(good: Path, out: Path) -> None:
    """A finalized log with one chunk in the middle overwritten (a bad sector)."""
    shutil.copy(good, out)
    c = _chunks(good)[len(_chunks(good)) // 2]
    _smash(out, c.chunk_start_offset + c.chunk_length // 2)


def record_damaged_near_start_unfinalized(good: Path, out: Path) -> None:
    """A log whose writer was killed (no summary: cut inside a late chunk)
    and whose second chunk is damaged: everything after it still reads."""
    chunks = _chunks(good)
    shutil.copy(good, out)
    with open(out, "r+b") as f:
        f.truncate(chunks[-2].chunk_start_offset + chunks[-2].chunk_length // 2)
    _smash(out, chunks[1].chunk_start_offset + 200)


def first_chunk_damaged(good: Path, out: Path) -> None:
    """The first chunk (channels and the tree structure) overwritten."""
    shutil.copy(good, out)
    c = _chunks(good)[0]
    _smash(out, c.chunk_start_offset + c.chunk_length // 2)


def _spoof(out: Path, structure: bytes, tick: bytes, metadata: dict | None = None) -> None:
    """An MCAP file that claims to be a Reparto log, with the given records."""
    with open(out, "wb") as f:
        w = Writer(f)
        w.start(profile=PROFILE, library=f"{LIBRARY} spoofed")
        sid = w.register_schema("any", "jsonschema", b"{}")
        w.add_message(w.register_channel("/tree/structure", "json", sid), 0, structure, 0, 0)
        w.add_message(w.register_channel("/tree/ticks", "json", sid), 0, tick, 0, 0)
        for name, values in (metadata or {}).items():
            w.add_metadata(name, values)
        w.finish()


_NODE = b'{"t_s": 0, "nodes": [{"id": 0, "name": "a", "kind": "sequence", "parent": null, "children": []}]}'
_TICK = b'{"tick": 0, "t_s": 0.0, "root_status": "SUCCESS", "nodes": [{"id": 0, "status": "SUCCESS"}]}'


def spoofed_bad_json(_good: Path, out: Path) -> None:
    _spoof(out, b'{"nodes": [', b"\xff\xfe not utf-8")


def spoofed_missing_fields(_good: Path, out: Path) -> None:
    _spoof(out, b'{"t_s": 0, "nodes": [{"id": 0}]}', b'{"tick": 0, "nodes": [{"id": 7, "status": "BOGUS"}]}')


def spoofed_tick_for_unknown_node(_good: Path, out: Path) -> None:
    _spoof(
        out,
        _NODE,
        b'{"tick": 0, "t_s": 0.0, "root_status": "SUCCESS", "nodes": [{"id": 0, "status": "NOPE"}, '
        b'{"id": 5, "status": "SUCCESS"}]}',
    )


def spoofed_tick_index(_good: Path, out: Path) -> None:
    _spoof(
        out, _NODE, _TICK, {"reparto.tick_index": {"ticks_ns": "[[0, oops"}, "reparto.outcome": {"status": "SUCCESS"}}
    )


def fifo(_good: Path, out: Path) -> None:
    os.mkfifo(out)


BAD_LOGS = {
    "chunk_damaged_mid_file": (chunk_damaged_mid_file, ("read", "damaged")),
    "record_damaged_near_start_unfinalized": (
        record_damaged_near_start_unfinalized,
        ("read", "damaged records in bytes"),
    ),
    "first_chunk_damaged": (first_chunk_damaged, ("refused", "no tree structure|log has no tick 0")),
    "spoofed_bad_json": (spoofed_bad_json, ("refused", "damaged or foreign record in the log (JSONDecodeError")),
    "spoofed_missing_fields": (spoofed_missing_fields, ("refused", "damaged or foreign record in the log (KeyError")),
    "spoofed_tick_for_unknown_node": (spoofed_tick_for_unknown_node, ("either", "damaged or foreign record")),
    "spoofed_tick_index": (spoofed_tick_index, ("read", "tick index metadata is damaged")),
    "fifo": (fifo, ("refused", "not a regular file (a FIFO")),
}
