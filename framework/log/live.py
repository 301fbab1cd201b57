"""The log's channels, live: a Foxglove WebSocket server a run serves while it runs.

``reparto run MISSION --foxglove [--port N]`` adds a :class:`FoxgloveLive`
observer. It selects and encodes each tick exactly as the recorder does
(:class:`~.selection.TickSelector`, :class:`~.encoder.TickEncoder`) and
publishes the messages on the same topics with the same schemas through
``foxglove-sdk``'s WebSocket server (protocol ``foxglove.websocket.v1``),
so Foxglove connected to ``ws://127.0.0.1:8765`` shows what the log will.

The server listens on loopback unless ``host`` says otherwise. Messages
written once (the map, the scene, the robot model, the tree structure) are
sent again when a client subscribes to their channel, so a client that
connects mid-run still sees the whole scene. Log time is mission time, as
in the file.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from typing import Any

from ..observer import TickObserver
from ..ticks import NodeInfo, Telemetry, TickRecord
from ..world import SiteInfo
from .encoder import STATIC_TOPICS, TickEncoder
from .schemas import CHANNELS, schema_bytes
from .selection import TickSelector

DEFAULT_PORT = 8765
"""Foxglove's default WebSocket port."""


def _schema(ch):
    import foxglove
    from mcap_protobuf.schema import build_file_descriptor_set

    from .recorder import _PROTO_CLASSES

    if ch.encoding == "json":
        return foxglove.Schema(name=ch.schema, encoding="jsonschema", data=schema_bytes(ch.schema))
    fds = build_file_descriptor_set(_PROTO_CLASSES[ch.schema])
    return foxglove.Schema(name=ch.schema, encoding="protobuf", data=fds.SerializeToString())


class FoxgloveLive(TickObserver):
    """Serves a run's channels over the Foxglove WebSocket protocol
    (a tick observer). ``port`` 0 picks a free port (see :attr:`port`)."""

    name = "foxglove live feed"

    def __init__(
        self,
        site: SiteInfo | None = None,
        *,
        scene=None,
        robot_urdf=None,
        robot_frames=None,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
    ):
        import foxglove

        self._context = foxglove.Context()
        self._channels = {
            ch.topic: foxglove.Channel(
                ch.topic, schema=_schema(ch), message_encoding=ch.encoding, context=self._context
            )
            for ch in CHANNELS
        }
        self._static: dict[str, list[tuple[int, bytes]]] = {t: [] for t in STATIC_TOPICS}
        self._resend: set[str] = set()
        self._lock = threading.Lock()
        self._server = foxglove.start_server(
            name="reparto", host=host, port=port, context=self._context, server_listener=_listener(self)
        )
        self.host, self.port = host, self._server.port
        self._select = TickSelector(robot_frames=robot_frames)
        self._encoder = TickEncoder(self._publish, site, scene=scene, robot_urdf=robot_urdf, robot_frames=robot_frames)
        self._encoder.start()
        self._closed = False

    @property
    def url(self) -> str:
        """Where Foxglove connects (``Open connection`` -> Foxglove WebSocket)."""
        return f"ws://{self.host}:{self.port}"

    def on_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        self._encoder.structure(nodes, t_s)

    def on_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        if self._resend:
            self._send_static_again()
        self._encoder.tick(self._select(record, telemetry, blackboard))

    def on_close(self, outcome) -> None:
        self.close()

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if not self._closed:
            self._closed = True
            self._server.stop()

    # ----------------------------------------------------------- internals
    def _publish(self, topic: str, ns: int, data: bytes, seq: int) -> None:
        if topic in self._static:
            self._static[topic].append((ns, data))
        self._channels[topic].log(data, log_time=ns)

    def _subscribed(self, topic: str) -> None:  # the server's thread
        if topic in self._static:
            with self._lock:
                self._resend.add(topic)

    def _send_static_again(self) -> None:
        with self._lock:
            topics, self._resend = self._resend, set()
        for topic in topics:
            for ns, data in self._static[topic]:
                self._channels[topic].log(data, log_time=ns)


def _listener(live: FoxgloveLive):
    """A foxglove-sdk ServerListener: only subscriptions matter here."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_subscribe(self, client, channel) -> None:
            live._subscribed(channel.topic)

    return Listener()
