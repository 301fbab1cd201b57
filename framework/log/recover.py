"""Rewrite a log that has no summary (killed writer) as a finalized, indexed file."""

from __future__ import annotations

import os

from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer


def recover(src: str | os.PathLike, dst: str | os.PathLike) -> int:
    """Copy every readable record of ``src`` into ``dst`` with a summary and
    index; returns the number of messages kept. Stops at the first damaged
    record (the chunk a SIGKILL interrupted)."""
    n = 0
    with open(src, "rb") as f, open(dst, "wb") as out:
        w = Writer(out, chunk_size=512 * 1024, compression=CompressionType.ZSTD)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        started = False
        try:
            for r in StreamReader(f, record_size_limit=os.path.getsize(src)).records:
                if not started and hasattr(r, "library") and hasattr(r, "profile"):
                    w.start(profile=r.profile, library=r.library)
                    started = True
                elif isinstance(r, Schema):
                    schemas[r.id] = w.register_schema(r.name, r.encoding, r.data)
                elif isinstance(r, Channel) and r.id not in channels:
                    channels[r.id] = w.register_channel(
                        r.topic, r.message_encoding, schemas.get(r.schema_id, 0), dict(r.metadata)
                    )
                elif isinstance(r, Metadata):
                    w.add_metadata(r.name, dict(r.metadata))
                elif isinstance(r, Message) and r.channel_id in channels:
                    w.add_message(channels[r.channel_id], r.log_time, r.data, r.publish_time, r.sequence)
                    n += 1
        except Exception:  # noqa: BLE001 - the damaged tail ends the copy
            pass
        if not started:
            w.start()
        w.finish()
    return n
