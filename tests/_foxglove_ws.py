"""A plain WebSocket client of the Foxglove protocol, for the tests that
connect to ``reparto run --foxglove`` or to :class:`FoxgloveLive` directly.

foxglove-sdk (0.30, like foxglove_bridge 3) names the protocol
``foxglove.sdk.v1`` in the handshake and refuses the old name
``foxglove.websocket.v1`` alone, so the client offers both, as current
Foxglove and Lichtblick clients do."""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable, Iterator

import websocket

SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]


def connect(url: str, timeout_s: float = 10.0) -> websocket.WebSocket:
    return websocket.create_connection(url, subprotocols=SUBPROTOCOLS, timeout=timeout_s)


def next_json(ws: websocket.WebSocket, op: str) -> dict:
    """The next text frame whose ``op`` is ``op`` (binary frames skipped)."""
    while True:
        frame = ws.recv()
        if isinstance(frame, str) and json.loads(frame).get("op") == op:
            return json.loads(frame)


def advertised(ws: websocket.WebSocket, count: int) -> dict[str, dict]:
    """The advertised channels by topic, once ``count`` have been advertised."""
    channels: dict[str, dict] = {}
    while len(channels) < count:
        channels.update({c["topic"]: c for c in next_json(ws, "advertise")["channels"]})
    return channels


def subscribe(ws: websocket.WebSocket, channels: dict[str, dict], topics: Iterable[str]) -> dict[int, str]:
    """Subscribe to ``topics``; returns subscription id -> topic."""
    subs = {i: topic for i, topic in enumerate(topics, start=1)}
    ws.send(
        json.dumps(
            {"op": "subscribe", "subscriptions": [{"id": i, "channelId": channels[t]["id"]} for i, t in subs.items()]}
        )
    )
    return subs


def messages(ws: websocket.WebSocket, subs: dict[int, str]) -> Iterator[tuple[str, int, bytes]]:
    """``(topic, log_time_ns, payload)`` of each messageData frame received."""
    while True:
        frame = ws.recv()
        if isinstance(frame, bytes) and frame[0] == 1:  # messageData
            sub, log_time_ns = struct.unpack_from("<IQ", frame, 1)
            yield subs[sub], log_time_ns, frame[13:]
