"""The viewer's web server: the page, a JSON API over a source, a WebSocket.

aiohttp (one well-kept library for HTTP and WebSockets, asyncio-native)
runs on its own thread with its own event loop, so the page never blocks
the thread that feeds it (in ``reparto run --view``, the log writer's
process: :mod:`.served`; the mission's process runs no server). Blocking
reads of a log run in the loop's thread pool. Routes::

    GET /                   the page (HTML/JS/CSS shipped in the package, no CDN)
    GET /api/meta           structure, site, tick range, outcome, warnings
    GET /api/state?tick=N   one tick and the world then (or ?t=SECONDS)
    GET /api/timeline       skill bars and markers of the whole run
    GET /api/ports          declared reads/writes of the installed skills
    GET /api/map.png        the occupancy map
    GET /api/camera?t=S     the wrist-camera JPEG at or before S
    GET /api/stats          what serving has cost: the server's CPU seconds, heads
                            sent, their CPU seconds and bytes, the pusher's wake-ups,
                            requests served, the pages' draw times, the live
                            feed's seconds keeping ticks (all of the serving process: with
                            ``reparto run --view``, the log process's)
    GET /ws                 live: {"type": "head", "state": ..., "timeline": ...} as ticks come
                            (the timeline at most every TIMELINE_PERIOD_S),
                            each once the page has answered {"type": "drawn",
                            "ms": ...} to the last (see :meth:`ViewServer._push`);
                            "source" when the page should reload (the log took over)

It listens on 127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from importlib import resources
from typing import Any

from aiohttp import WSMsgType, web

from ..errors import InputError
from ..terminal import printable
from . import DEFAULT_HOST, DEFAULT_PORT

NOTIFY_PERIOD_S = 0.1
"""A paced run's page gets a head at most this often (wall time): at most 10
page updates/s, each a state built on the server's thread (which shares the
GIL with the mission)."""
ANSWER_TIMEOUT_S = 2.0
"""A page that has not answered a head for this long gets the next one anyway."""
MAX_SPACING_S = 2.5
"""Under a CPU budget, a page still gets a head at least this often. At 1 s
this floor, not the budget, set the pace (an update costs Chromium ~25 ms of
CPU and takes the page ~40 ms to paint, so the 2 % budget asks for ~2 s), and
the browser's CPU, the largest part of a live view's cost, was twice the budget's."""
TIMELINE_PERIOD_S = 1.0
"""A head carries the whole timeline at most this often (and the last one
always): the page redraws it with the head, in the same frame, rather than
asking for it apart (a second request, a second redraw)."""


def threads_cpu_s(native_ids) -> float | None:
    """CPU seconds (user + system) of this process's threads ``native_ids``
    (``threading.get_native_id``), from ``/proc``; None where there is none."""
    total = 0
    for tid in native_ids:
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                stat = f.read()
        except OSError:
            return None
        rest = stat[stat.rindex(")") + 2 :].split()
        total += int(rest[11]) + int(rest[12])
    return total / os.sysconf("SC_CLK_TCK")


def _json(data: Any, status: int = 200) -> web.Response:
    return web.Response(
        text=json.dumps(data, separators=(",", ":"), allow_nan=False),
        status=status,
        content_type="application/json",
        headers={"Cache-Control": "no-store"},
    )


def _error(message: str, status: int = 400) -> web.Response:
    return _json({"error": message}, status)


def _number(request: web.Request, key: str) -> float | None:
    text = request.query.get(key)
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise web.HTTPBadRequest(text=f"{key} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise web.HTTPBadRequest(text=f"{key} must be finite")
    return value


class ViewServer:
    """Serves one source (a :class:`LogSource` or a :class:`LiveSource`),
    which :meth:`set_source` may replace (the live run's log, once written)."""

    def __init__(self, source, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT):
        self.source = source
        self.host, self.port = host, port
        self.loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._runner: web.AppRunner | None = None
        self._sockets: set[web.WebSocketResponse] = set()
        self._awaiting: dict[web.WebSocketResponse, float] = {}
        """Open pages sent a head they have not answered yet: when it was sent (``time.perf_counter`` s)."""
        self._page_ms: float | None = None
        self.page_ms: list[float] = []
        """Every draw time the pages answered, ms (what the pacing spaced the heads by)."""
        """How long the pages take to draw a head (their answers, smoothed), ms."""
        self._next_at = -math.inf
        """When (``time.perf_counter`` s) the pages may get the next head (the pacing)."""
        self._wake: asyncio.Event | None = None
        self._generation = 0
        self._ports: dict | None = None
        self._warned = len(getattr(source, "warnings", []))
        """The source's warnings already printed (``reparto view`` prints those of opening)."""
        self._feed = getattr(source, "feed", None)
        """The live feed served (kept after the written log takes over: its cost is in /api/stats)."""
        self._thread_ids: set[int] = set()
        """Native ids of the threads serving (the loop's and its pool's): their CPU is the server's cost."""
        self.heads_sent = 0
        self.head_cpu_s = 0.0
        """CPU seconds spent building and encoding the heads sent."""
        self.wakeups = 0
        """Times the pusher was woken (each a GIL hand-over from the loop's thread)."""
        self.requests = 0
        """HTTP requests answered (the WebSocket's opening included)."""
        self.bytes_sent = 0
        """Bytes of the heads sent over the WebSockets (all pages)."""
        self.failure: str | None = None
        """What went wrong serving (one line; the first failure), None while
        all is well. A live run's feed gets it too, and the run ends as ERROR."""

    @property
    def url(self) -> str:
        host = self.host if ":" not in self.host else f"[{self.host}]"
        return f"http://{host}:{self.port}/"

    # ---------------------------------------------------------- lifecycle
    def start(self) -> str:
        """Bind and serve on a background thread; returns the URL. Raises
        OSError when the port cannot be bound (in use, not allowed)."""
        ready = threading.Event()
        failure: list[BaseException] = []

        def serve() -> None:
            self._thread_ids.add(threading.get_native_id())
            loop = asyncio.new_event_loop()
            loop.set_default_executor(
                ThreadPoolExecutor(
                    4, "reparto-view", initializer=lambda: self._thread_ids.add(threading.get_native_id())
                )
            )
            self.loop = loop
            asyncio.set_event_loop(loop)
            try:
                loop.run_until_complete(self._start())
            except BaseException as exc:  # noqa: BLE001 - handed to the caller
                failure.append(exc)
                ready.set()
                loop.close()
                return
            ready.set()
            loop.run_forever()
            loop.run_until_complete(self._stop())
            loop.close()

        self._thread = threading.Thread(target=serve, name="reparto-view", daemon=True)
        self._thread.start()
        ready.wait()
        if failure:
            raise failure[0]
        return self.url

    async def _start(self) -> None:
        app = web.Application(middlewares=[self._count])
        static = resources.files("reparto.framework.view") / "static"
        app.router.add_get("/", self._index)
        app.router.add_static("/static/", str(static), show_index=False)
        app.router.add_get("/api/meta", self._meta)
        app.router.add_get("/api/state", self._state)
        app.router.add_get("/api/timeline", self._timeline)
        app.router.add_get("/api/ports", self._ports_handler)
        app.router.add_get("/api/map.png", self._map)
        app.router.add_get("/api/camera", self._camera)
        app.router.add_get("/api/stats", self._stats)
        app.router.add_get("/ws", self._ws)
        self._wake = asyncio.Event()
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        if self.port == 0:
            self.port = self._runner.addresses[0][1]
        self._pusher = asyncio.ensure_future(self._push_or_fail())

    async def _stop(self) -> None:
        self._pusher.cancel()
        for ws in list(self._sockets):
            await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    def stop(self) -> None:
        """Stop serving and join the thread (idempotent)."""
        if self.loop is not None and self._thread is not None and self._thread.is_alive():
            self.loop.call_soon_threadsafe(self.loop.stop)
            self._thread.join(timeout=10)

    def notify(self) -> None:
        """Thread-safe: there is a new tick (or the run ended)."""
        loop, wake = self.loop, self._wake
        if loop is not None and wake is not None and not loop.is_closed():
            loop.call_soon_threadsafe(wake.set)

    def set_source(self, source) -> None:
        """Serve ``source`` from now on; open pages reload."""
        self.source = source
        self._warned = len(getattr(source, "warnings", []))
        self._feed = getattr(source, "feed", self._feed)
        self.reload()

    def reload(self) -> None:
        """Thread-safe: open pages load the source's meta again (a live
        run's world is built: its map is drawn before the first tick)."""
        self._generation += 1
        self.notify()

    # ----------------------------------------------------------- handlers
    def fail(self, where: str, exc: BaseException) -> None:
        """Serving failed unexpectedly (a bug, not bad input): say so on the
        terminal, keep it (:attr:`failure`), and hand it to a live run's
        feed, whose next tick ends the run as ERROR."""
        line = printable(f"viewer: error: {where}: {type(exc).__name__}: {exc}")
        print(line, file=sys.stderr, flush=True)
        if self.failure is None:
            self.failure = line
        for feed in (getattr(self.source, "feed", None), self._feed):
            if feed is not None and feed.failure is None:
                feed.failure = line

    async def _push_or_fail(self) -> None:
        try:
            await self._push()
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # noqa: BLE001 - the page would stop following: the run is an error
            self.fail("sending the page the run", exc)

    @web.middleware
    async def _count(self, request: web.Request, handler):
        """Counts requests; an unexpected failure answering one is the
        viewer's failure (:meth:`fail`), answered 500 with the reason."""
        self.requests += 1
        try:
            return await handler(request)
        except (web.HTTPException, ConnectionError):  # an answer, a page gone: not failures
            raise
        except Exception as exc:  # noqa: BLE001 - a bug: said, kept, answered
            self.fail(f"answering {request.path}", exc)
            return _error(f"the viewer failed: {type(exc).__name__}: {exc}", 500)

    async def _index(self, request: web.Request) -> web.Response:
        page = (resources.files("reparto.framework.view") / "static" / "index.html").read_text(encoding="utf-8")
        return web.Response(text=page, content_type="text/html", headers={"Cache-Control": "no-store"})

    async def _blocking(self, fn, *args):
        """``fn(*args)`` on the loop's pool (a log's reads block), but here
        for a live source: it answers from memory in milliseconds, and each
        hand-over to the pool and back is a thread that takes the GIL from
        the mission's tick."""
        if self.source.live:
            return fn(*args)
        return await asyncio.get_running_loop().run_in_executor(None, fn, *args)

    async def _meta(self, request: web.Request) -> web.Response:
        return _json(await self._blocking(self.source.meta))

    async def _state(self, request: web.Request) -> web.Response:
        source = self.source
        tick, t = _number(request, "tick"), _number(request, "t")
        if tick is None and t is None:
            return _error("give tick=N or t=SECONDS")
        if tick is None:
            tick = source.tick_near(t)
        try:
            state = await self._blocking(source.state, int(tick))
        except InputError as exc:  # a damaged record the reader could not read around
            return _error(self._say(exc), 500)
        finally:
            self._report_warnings(source)
        if state is None:
            return _error("no tick yet", 404)
        return _json(state)

    def _report_warnings(self, source) -> None:
        """Print to the terminal the warnings a read has added (damage found
        after opening: the page shows them from the state it gets)."""
        warnings = getattr(source, "warnings", [])
        if source is self.source and len(warnings) > self._warned:
            for line in warnings[self._warned :]:
                print(printable(line), file=sys.stderr, flush=True)
            self._warned = len(warnings)

    @staticmethod
    def _say(exc: InputError) -> str:
        """An InputError's line, printed once to the terminal too."""
        text = str(exc)  # (also right for one unpickled from the timeline's process)
        print(printable(text), file=sys.stderr, flush=True)
        return text

    async def _timeline(self, request: web.Request) -> web.Response:
        try:
            return _json(await self._blocking(self.source.timeline))
        except InputError as exc:
            return _error(self._say(exc), 500)

    async def _ports_handler(self, request: web.Request) -> web.Response:
        if self._ports is None:
            from .model import skill_ports

            nodes = (await self._blocking(self.source.meta))["nodes"]
            self._ports = await self._blocking(skill_ports, [n["skill"] for n in nodes if n["skill"]])
        return _json(self._ports)

    async def _map(self, request: web.Request) -> web.Response:
        png = self.source.map_png()
        if png is None:
            return _error("this log has no map", 404)
        return web.Response(body=png, content_type="image/png", headers={"Cache-Control": "no-store"})

    async def _camera(self, request: web.Request) -> web.Response:
        t = _number(request, "t")
        if t is None:
            return _error("give t=SECONDS")
        try:
            jpeg = await self._blocking(self.source.camera, t)
        except InputError as exc:
            return _error(self._say(exc), 500)
        if jpeg is None:
            return _error("no camera frame at that time", 404)
        return web.Response(body=jpeg, content_type="image/jpeg")

    async def _stats(self, request: web.Request) -> web.Response:
        feed = self._feed
        return _json(
            {
                "server_cpu_s": threads_cpu_s(list(self._thread_ids)),
                "heads_sent": self.heads_sent,
                "head_cpu_s": round(self.head_cpu_s, 4),
                "wakeups": self.wakeups,
                "requests": self.requests,
                "bytes_sent": self.bytes_sent,
                "page_ms": self.page_ms[-100:],
                "feed_tick_s": round(feed.tick_s, 4) if feed is not None else None,
                "feed_ticks": len(feed.records) if feed is not None else None,
            }
        )

    async def _ws(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=20)
        await ws.prepare(request)
        self._sockets.add(ws)
        await ws.send_str(json.dumps({"type": "hello", "live": self.source.live, "generation": self._generation}))
        if self._wake is not None:
            self._wake.set()  # a page to follow the run: the pusher sends it the newest head
        try:
            async for msg in ws:
                if msg.type == WSMsgType.ERROR:
                    break
                if msg.type == WSMsgType.TEXT:
                    self._answered(ws, msg.data)
        finally:
            self._sockets.discard(ws)
            self._awaiting.pop(ws, None)
        return ws

    def _answered(self, ws: web.WebSocketResponse, text: str) -> None:
        """A page's ``{"type": "drawn", "ms": M}``: it is ready for the next head."""
        try:
            msg = json.loads(text)
            ms = float(msg.get("ms", 0.0)) if isinstance(msg, dict) and msg.get("type") == "drawn" else None
        except (ValueError, TypeError):
            ms = None
        if ms is None:
            return
        if math.isfinite(ms) and ms >= 0:
            ms = min(ms, 1000.0)
            self.page_ms.append(round(ms, 1))
            # smoothed, from the first answer (not from 0: the first head, the page's whole layout, is its costliest)
            self._page_ms = ms if self._page_ms is None else 0.7 * self._page_ms + 0.3 * ms
        self._awaiting.pop(ws, None)
        if self._wake is not None:
            self._wake.set()

    def _want(self, at_s: float) -> None:
        """Have the live feed wake the pusher at its first tick at or after
        ``at_s`` (``time.perf_counter`` s; inf: at none)."""
        feed = getattr(self.source, "feed", None)
        if feed is not None:
            feed.due_s = at_s

    async def _push(self) -> None:
        """Send the newest state to the open pages whenever woken. A page
        gets a head only after it has answered that it drew the last one
        (or ``ANSWER_TIMEOUT_S`` passed), so a page that cannot keep up gets
        fewer frames, never a queue. The state is built and encoded here, on
        the loop's thread (from memory, ~2 ms: no hand-over to the pool),
        once for all pages. Heads are spaced: at most every
        ``NOTIFY_PERIOD_S`` on a paced run; with a CPU budget (an unpaced
        run: :data:`~reparto.framework.view.live.CPU_BUDGET`) so that the
        last one's cost (building it here, drawing it there) is that
        fraction of the time since. No timer: the pusher tells the feed when
        it wants to be woken (:meth:`_want`) and the mission's first tick
        after that wakes it, so with no page open, while the pages draw and
        between spaced heads this thread sleeps and the tick's thread keeps
        the GIL. The mission never waits for the page, and the page takes no
        more of the machine than the budget."""
        sent_generation, sent_tick, sent_running = self._generation, None, None
        timeline_at = -math.inf
        assert self._wake is not None
        while True:
            await self._wake.wait()
            self._wake.clear()
            self.wakeups += 1
            if not self._sockets:
                self._want(math.inf)  # no page: the ticks wake nobody (a page connecting wakes this)
                continue
            if self._generation != sent_generation:
                sent_generation = self._generation
                self._awaiting.clear()
                await self._broadcast({"type": "source", "generation": sent_generation}, self._sockets)
                self._want(time.perf_counter())  # the pages reload: the next tick brings them a head
                continue
            source = self.source
            if not source.live:
                continue
            running = source.feed.outcome is None
            now = time.perf_counter()
            if running and now < self._next_at:  # spaced: the first tick after (the run's end comes at once)
                self._want(self._next_at)
                continue
            ready = [ws for ws in self._sockets if now - self._awaiting.get(ws, -math.inf) >= ANSWER_TIMEOUT_S]
            if not ready:  # the pages draw: an answer wakes this, a page that never answers gets the next anyway
                self._want(min(self._awaiting.values()) + ANSWER_TIMEOUT_S)
                continue
            head = source.head
            if head is None or (head == sent_tick and running == sent_running):
                self._want(now if running else math.inf)  # nothing new: the next tick
                continue
            with_timeline = not running or now - timeline_at >= TIMELINE_PERIOD_S
            text, cost_s = self._head_text(source, head, running, with_timeline)
            sent_tick, sent_running = head, running
            sent_at = time.perf_counter()
            if with_timeline:
                timeline_at = sent_at
            for ws in ready:
                self._awaiting[ws] = sent_at
            await self._broadcast(text, ready)
            self.heads_sent += 1
            self.bytes_sent += len(text) * len(ready)
            self.head_cpu_s += cost_s
            budget = source.feed.cpu_budget
            # spaced by their cost: ticks go on meanwhile, the next head is the newest
            spacing = (
                min(MAX_SPACING_S, (cost_s + (self._page_ms or 0.0) / 1000.0) / budget) if budget else NOTIFY_PERIOD_S
            )
            self._next_at = sent_at + spacing
            self._want(sent_at + ANSWER_TIMEOUT_S)  # the pages' answers wake this before

    @staticmethod
    def _head_text(source, head: int, running: bool, with_timeline: bool) -> tuple[str, float]:
        """The head message for ``head`` (with the timeline so far, if
        asked), encoded, and the CPU seconds it took."""
        t0 = time.thread_time()
        message = {"type": "head", "tick": head, "running": running, "outcome": source.feed.outcome}
        message["state"] = source.state(head)
        if with_timeline:
            message["timeline"] = source.timeline()
        text = json.dumps(message, separators=(",", ":"), allow_nan=False)
        return text, time.thread_time() - t0

    async def _broadcast(self, message: dict | str, sockets) -> None:
        text = message if isinstance(message, str) else json.dumps(message, separators=(",", ":"), allow_nan=False)
        for ws in list(sockets):
            try:
                await ws.send_str(text)
            except (ConnectionError, RuntimeError):
                self._sockets.discard(ws)
