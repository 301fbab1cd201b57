"""The live feed drops frames for the page, never queues them: a page gets
the next head only once it has answered that it drew the last one."""

from __future__ import annotations

import asyncio
import json
import time

import aiohttp
from reparto.framework.ticks import NodeInfo, NodeTick, TickRecord
from reparto.framework.view.live import LiveFeed, LiveSource
from reparto.framework.view.server import ANSWER_TIMEOUT_S, ViewServer


def _tick(feed: LiveFeed, i: int) -> None:
    feed.on_tick(TickRecord(i, i * 0.05, "RUNNING", (NodeTick(0, "RUNNING"),)), None, {})


def _serve(name: str) -> tuple[LiveFeed, ViewServer, str]:
    """A live feed of a one-node tree, served on a free loopback port."""
    feed = LiveFeed()
    server = ViewServer(LiveSource(feed, name), port=0)
    url = server.start()
    feed.notify = server.notify
    feed.on_structure([NodeInfo(0, "wait", "skill", None, skill="wait")], 0.0)
    return feed, server, url


async def _first_head(ws, feed: LiveFeed, server: ViewServer, ticks: int) -> dict:
    """The hello, then ``ticks`` ticks of the mission, then the head the page gets."""
    assert json.loads((await ws.receive(timeout=10)).data)["type"] == "hello"
    for i in range(ticks):
        _tick(feed, i)
    server.notify()
    return json.loads((await ws.receive(timeout=10)).data)


def test_a_page_gets_the_newest_head_only_after_it_drew_the_last():
    feed, server, url = _serve("pacing")

    async def page() -> list:
        seen = []
        async with aiohttp.ClientSession() as s, s.ws_connect(url + "ws") as ws:
            first = await _first_head(ws, feed, server, 5)
            seen.append(first["tick"])
            for i in range(5, 200):  # the mission goes on; the page has not answered
                _tick(feed, i)
                server.notify()
            try:
                extra = await ws.receive(timeout=ANSWER_TIMEOUT_S / 4)
                seen.append(json.loads(extra.data)["tick"])  # a head the page did not ask for: fails below
            except TimeoutError:
                pass
            await ws.send_str(json.dumps({"type": "drawn", "ms": 5.0}))
            second = json.loads((await ws.receive(timeout=10)).data)
            seen.append(second["tick"])
            assert second["type"] == "head" and second["state"]["tick"] == second["tick"]
            async with s.get(url + "api/stats") as r:
                stats.update(await r.json())
        return seen

    stats: dict = {}

    try:
        seen = asyncio.run(page())
    finally:
        server.stop()
    assert seen[0] <= 4 and seen[1:] == [199], seen  # the ticks in between were dropped, the newest sent
    # what serving cost: the two heads sent, the server's threads' CPU, the feed's on the tick's thread
    assert stats["heads_sent"] == 2 and stats["feed_ticks"] == 200, stats
    assert stats["server_cpu_s"] >= 0 and stats["feed_tick_s"] > 0, stats


def test_threads_cpu_counts_the_threads_named():
    import threading
    import time

    from reparto.framework.view.server import threads_cpu_s

    ids: dict[str, int] = {}
    spun, done = threading.Event(), threading.Event()

    def busy() -> None:
        ids["busy"] = threading.get_native_id()
        end = time.thread_time() + 0.3
        while time.thread_time() < end:
            pass
        spun.set()
        done.wait()

    def idle() -> None:
        ids["idle"] = threading.get_native_id()
        done.wait()

    threads = [threading.Thread(target=busy), threading.Thread(target=idle)]
    for t in threads:
        t.start()
    try:
        assert spun.wait(30)
        busy_s, idle_s = threads_cpu_s([ids["busy"]]), threads_cpu_s([ids["idle"]])
        both = threads_cpu_s([ids["busy"], ids["idle"]])
    finally:
        done.set()
        for t in threads:
            t.join()
    assert busy_s is not None and idle_s is not None and both is not None
    assert busy_s >= 0.25 and idle_s < 0.05 and abs(both - (busy_s + idle_s)) < 1e-9, (busy_s, idle_s, both)


def test_the_first_and_the_last_head_carry_the_timeline():
    """The page redraws the timeline from the heads (no request of its own
    while live): the first head and the run's last carry it whole."""
    from reparto.framework.runner import Outcome

    feed, server, url = _serve("timeline")

    async def page() -> list:
        heads = []
        async with aiohttp.ClientSession() as s, s.ws_connect(url + "ws") as ws:
            heads.append(await _first_head(ws, feed, server, 10))
            await ws.send_str(json.dumps({"type": "drawn", "ms": 1.0}))
            feed.on_tick(TickRecord(10, 0.5, "SUCCESS", (NodeTick(0, "SUCCESS"),)), None, {})
            feed.on_close(Outcome("SUCCESS", ticks=11))
            heads.append(json.loads((await ws.receive(timeout=10)).data))
        return heads

    try:
        first, last = asyncio.run(page())
    finally:
        server.stop()
    assert first["running"] and first["timeline"]["ticks"] == first["tick"] + 1
    assert not last["running"] and last["tick"] == 10 and last["timeline"]["ticks"] == 11
    assert last["timeline"]["bars"] == [[0, 0, 10, 0.0, 0.5, "SUCCESS"]], last["timeline"]


def test_the_ticks_wake_the_server_only_when_a_page_can_take_a_head():
    """No page open: the ticks never wake the server (the structure's one
    wake-up only). A page that answers at once, on a paced run (20 ticks a
    second): heads at most every NOTIFY_PERIOD_S, each woken by a tick."""
    from reparto.framework.view.server import NOTIFY_PERIOD_S

    feed, server, url = _serve("due")

    async def run() -> tuple[dict, dict, list]:
        async with aiohttp.ClientSession() as s:
            for i in range(300):  # nobody watching
                _tick(feed, i)
            await asyncio.sleep(0.2)
            async with s.get(url + "api/stats") as r:
                alone = await r.json()
            heads: list = []
            async with s.ws_connect(url + "ws") as ws:

                async def answer() -> None:
                    async for msg in ws:
                        data = json.loads(msg.data)
                        if data["type"] == "head":
                            heads.append((time.perf_counter(), data["tick"]))
                            await ws.send_str(json.dumps({"type": "drawn", "ms": 1.0}))

                reader = asyncio.ensure_future(answer())
                for i in range(300, 340):  # 2 s at 20 Hz
                    _tick(feed, i)
                    await asyncio.sleep(0.05)
                await asyncio.sleep(0.2)
                reader.cancel()
                async with s.get(url + "api/stats") as r:
                    watched = await r.json()
        return alone, watched, heads

    try:
        alone, watched, heads = asyncio.run(run())
    finally:
        server.stop()
    assert alone["wakeups"] == 1 and alone["heads_sent"] == 0, alone  # the structure's, then none for 300 ticks
    gaps = [b[0] - a[0] for a, b in zip(heads, heads[1:])]
    assert 5 <= len(heads) <= 2.0 / NOTIFY_PERIOD_S + 1, heads  # ~10 a second, never more
    assert min(gaps) >= NOTIFY_PERIOD_S - 0.01, gaps
    assert [t for _, t in heads] == sorted({t for _, t in heads}), heads  # each the newest, none twice
    assert watched["wakeups"] <= 3 * len(heads) + 2, watched  # woken per head, not per tick (40 ticks)


class _BrokenState(LiveSource):
    """A live source whose state cannot be built (a bug in the viewer)."""

    def state(self, tick):
        raise ValueError("no state for you")


def test_a_viewer_that_fails_serving_fails_the_run_it_shows(capsys):
    import pytest
    from reparto.framework.view.live import ViewerError

    feed = LiveFeed()
    server = ViewServer(_BrokenState(feed, "broken"), port=0)
    url = server.start()
    feed.notify = server.notify
    feed.on_structure([NodeInfo(0, "wait", "skill", None, skill="wait")], 0.0)

    async def page() -> int:
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(url + "ws") as ws:
                assert json.loads((await ws.receive(timeout=10)).data)["type"] == "hello"
                _tick(feed, 0)  # the head for it cannot be built: the pusher fails
                server.notify()
                for _ in range(100):
                    if feed.failure is not None:
                        break
                    await asyncio.sleep(0.05)
            async with s.get(url + "api/state?tick=0") as r:  # a request that fails answers why
                return r.status

    try:
        status = asyncio.run(page())
    finally:
        server.stop()
    assert status == 500
    assert server.failure == feed.failure
    assert feed.failure is not None and "sending the page the run: ValueError: no state for you" in feed.failure
    assert "viewer: error: answering /api/state: ValueError: no state for you" in capsys.readouterr().err
    with pytest.raises(ViewerError, match="no state for you"):  # the runner ends the run as ERROR with this
        _tick(feed, 1)
