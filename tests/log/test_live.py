"""The live feed: a plain WebSocket client (tests/_foxglove_ws.py) sees the
log's channels advertised and receives ticks as the run goes."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("websocket")

from _foxglove_ws import advertised, connect, messages, next_json, subscribe  # noqa: E402
from _scripted_delivery import ROBOT_URDF, delivery_scene, delivery_site, delivery_steps  # noqa: E402
from reparto.framework.log.live import FoxgloveLive  # noqa: E402
from reparto.framework.log.schemas import CHANNELS  # noqa: E402


def test_a_websocket_client_sees_the_channels_and_the_ticks():
    live = FoxgloveLive(delivery_site(1), scene=delivery_scene(1), robot_urdf=ROBOT_URDF, port=0)
    try:
        assert live.host == "127.0.0.1" and live.port > 0  # loopback by default
        ws = connect(live.url)
        try:
            assert ws.getsubprotocol() == "foxglove.sdk.v1"
            assert next_json(ws, "serverInfo")["name"] == "reparto"
            channels = advertised(ws, len(CHANNELS))
            assert set(channels) == {c.topic for c in CHANNELS}
            assert (
                channels["/scan"]["schemaName"] == "foxglove.LaserScan" and channels["/scan"]["encoding"] == "protobuf"
            )
            assert channels["/tree/ticks"]["schemaName"] == "reparto.TreeTick"
            subs = subscribe(ws, channels, ["/tree/ticks", "/scene"])
            nodes, steps = delivery_steps(seed=1, max_ticks=40)
            live.on_structure(nodes, 0.0)
            got: dict[str, list] = {}
            for step in steps:
                live.on_tick(step.record, step.telemetry, step.blackboard)
            for topic, log_time_ns, payload in messages(ws, subs):
                got.setdefault(topic, []).append((log_time_ns, payload))
                if "/tree/ticks" in got and "/scene" in got:
                    break
            tick = json.loads(got["/tree/ticks"][0][1])
            assert tick["root_status"] == "RUNNING" and tick["nodes"]
            assert got["/tree/ticks"][0][0] == round(tick["t_s"] * 1e9)  # mission time, as in the file
        finally:
            ws.close()
    finally:
        live.close()
