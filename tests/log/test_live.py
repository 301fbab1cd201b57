"""The live feed: a plain WebSocket client sees the log's channels advertised
and receives ticks as the run goes.

The protocol is Foxglove's ``foxglove.websocket.v1``; foxglove-sdk (0.30, like
foxglove_bridge 3) names the same protocol ``foxglove.sdk.v1`` in the
handshake and refuses the old name alone, so the client offers both, as
current Foxglove and Lichtblick clients do."""

from __future__ import annotations

import json
import struct

import pytest

websocket = pytest.importorskip("websocket")

from _scripted_delivery import ROBOT_URDF, delivery_scene, delivery_site, delivery_steps  # noqa: E402
from reparto.framework.log.live import FoxgloveLive  # noqa: E402
from reparto.framework.log.schemas import CHANNELS  # noqa: E402


def _next_json(ws, op: str) -> dict:
    while True:
        frame = ws.recv()
        if isinstance(frame, str) and json.loads(frame).get("op") == op:
            return json.loads(frame)


def test_a_websocket_client_sees_the_channels_and_the_ticks():
    live = FoxgloveLive(delivery_site(1), scene=delivery_scene(1), robot_urdf=ROBOT_URDF, port=0)
    try:
        assert live.host == "127.0.0.1" and live.port > 0  # loopback by default
        ws = websocket.create_connection(
            live.url, subprotocols=["foxglove.websocket.v1", "foxglove.sdk.v1"], timeout=10
        )
        try:
            assert ws.getsubprotocol() == "foxglove.sdk.v1"
            assert _next_json(ws, "serverInfo")["name"] == "reparto"
            channels = {}
            while len(channels) < len(CHANNELS):
                channels.update({c["topic"]: c for c in _next_json(ws, "advertise")["channels"]})
            assert set(channels) == {c.topic for c in CHANNELS}
            assert (
                channels["/scan"]["schemaName"] == "foxglove.LaserScan" and channels["/scan"]["encoding"] == "protobuf"
            )
            assert channels["/tree/ticks"]["schemaName"] == "reparto.TreeTick"
            subs = {1: "/tree/ticks", 2: "/scene"}
            ws.send(
                json.dumps(
                    {
                        "op": "subscribe",
                        "subscriptions": [{"id": i, "channelId": channels[t]["id"]} for i, t in subs.items()],
                    }
                )
            )
            nodes, steps = delivery_steps(seed=1, max_ticks=40)
            live.on_structure(nodes, 0.0)
            got: dict[str, list] = {}
            for step in steps:
                live.on_tick(step.record, step.telemetry, step.blackboard)
            while "/tree/ticks" not in got or "/scene" not in got:
                frame = ws.recv()
                if isinstance(frame, bytes) and frame[0] == 1:  # messageData
                    sub, log_time_ns = struct.unpack_from("<IQ", frame, 1)
                    got.setdefault(subs[sub], []).append((log_time_ns, frame[13:]))
            tick = json.loads(got["/tree/ticks"][0][1])
            assert tick["root_status"] == "RUNNING" and tick["nodes"]
            assert got["/tree/ticks"][0][0] == round(tick["t_s"] * 1e9)  # mission time, as in the file
        finally:
            ws.close()
    finally:
        live.close()
