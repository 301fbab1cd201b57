"""The live page served from the log writer's process (``reparto run --view``).

The mission's process runs no server and no feed: the log process
(:mod:`reparto.framework.log.process`) already receives every tick as the
log's :class:`~reparto.framework.log.selection.LoggedTick`, so it keeps them
(:class:`~.live.LiveFeed`, :meth:`~.live.LiveFeed.on_logged`) and serves the
page (:class:`~.server.ViewServer`) there, at the log process's nice 10, on
whichever core the mission leaves. Measured before the move (bench/view.py
--live-only, docs/architecture.md): in the mission's process the server's
thread took the GIL from the tick and its socket writes woke the browser on
the mission's core (+50 preemptions and +12 GIL hand-overs of the tick's
thread a run), and the feed's records doubled the garbage collector's runs.

:class:`ServedView` is that process's half; the mission's half is
:class:`~reparto.framework.log.process.LogProcess` (``serve``,
``wait_for_ctrl_c``). Between them, on the log process's pipe: the parent
asks to serve (the child binds the port and answers with the URL or why
not, before the world is built), the ticks come as they do for the log, a
viewer failure goes back as ``("viewer-error", line)`` (the parent's
recorder looks for it once a batch and ends the run as ERROR), and after
the run the child serves the log it has just written until told to stop,
or until its parent is gone (end of file on the pipe).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

from ..log.selection import LoggedTick
from ..ticks import NodeInfo
from ..world import SiteInfo
from .live import LiveFeed, LiveSource


class ServedView:
    """A live feed and the server showing it, in the log writer's process.
    ``cpu_budget``: :data:`~.live.CPU_BUDGET` on an unpaced run, else None."""

    def __init__(self, mission: str, cpu_budget: float | None = None):
        self.feed = LiveFeed()
        self.feed.cpu_budget = cpu_budget
        self.source = LiveSource(self.feed, mission)
        self.server: Any = None
        self._reported: str | None = None

    def start(self, host: str, port: int) -> tuple:
        """Bind and serve: ``("serving", url)``, or ``("error", errno, why)``
        when the address cannot be bound (the parent says it in one line)."""
        from .server import ViewServer

        server = ViewServer(self.source, host, port)
        try:
            url = server.start()
        except OSError as exc:
            return ("error", exc.errno, exc.strerror or str(exc))
        self.server = server
        self.feed.notify = server.notify
        return ("serving", url)

    def watch(self, path: str | None, site: SiteInfo | None, options: Mapping[str, Any]) -> None:
        """The world is built (the log's ``open``): its map and places, the
        robot's footprint and frames, the scene's events; open pages draw the map now."""
        scene = options.get("scene")
        self.source.path = path or ""
        self.feed.watch(
            site,
            options.get("robot_urdf"),
            scene.events if scene is not None else (),
            robot_frames=options.get("robot_frames"),
        )
        self.server.reload()

    def structure(self, nodes: list[NodeInfo], t_s: float) -> None:
        try:
            self.feed.on_structure(nodes, t_s)
        except Exception as exc:  # noqa: BLE001 - a bug in the view: the viewer's failure, not the log's
            self.server.fail("keeping the run's tree", exc)

    def ticks(self, ticks: list[LoggedTick]) -> None:
        try:
            for lt in ticks:
                self.feed.on_logged(lt)
        except Exception as exc:  # noqa: BLE001 - a bug in the view: the viewer's failure, not the log's
            self.server.fail("keeping the run's ticks", exc)

    def finish(self, outcome: Mapping[str, Any]) -> None:
        self.feed.finish(outcome)

    def failure(self) -> str | None:
        """The viewer's failure (one line) not yet told to the parent, once."""
        line = self.server.failure if self.server is not None else None
        if line is None or line == self._reported:
            return None
        self._reported = line
        return line

    def serve_log(self, path: str | None) -> None:
        """The run is over and its log written at ``path``: serve that
        (seekable through its index); the open pages reload it. A log that
        cannot be opened, or none: the live view stays."""
        if path is None:
            return
        from ..errors import InputError
        from .logsource import LogSource

        try:
            self.server.set_source(LogSource(path))
        except InputError as exc:
            print(f"viewer: keeps the live view: {exc.diagnostics[0]}", file=sys.stderr, flush=True)

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
