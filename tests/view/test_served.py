"""The live page served from the log writer's process (``reparto run
--view``'s shape), driven without a world: a recorder feeds it ticks, the
page's API answers from that process."""

from __future__ import annotations

import json
import time
import urllib.request

from reparto.framework.log.process import FLUSH_AFTER_S, SEND_EVERY_TICKS, LogProcess, ViewRecorder
from reparto.framework.ticks import NodeInfo, NodeTick, TickRecord


def _get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.loads(r.read())


def _tick(rec: ViewRecorder, i: int) -> None:
    rec.on_tick(TickRecord(i, i * 0.05, "RUNNING", (NodeTick(0, "RUNNING", f"waited {i}"),), {"count": i}), None, {})


def test_the_log_process_serves_what_it_logs_a_tenth_of_a_second_behind(tmp_path):
    process = LogProcess()
    url = process.serve("127.0.0.1", 0, "served")
    assert url.startswith("http://127.0.0.1:")
    log = tmp_path / "log.mcap"
    rec = ViewRecorder(log, {"mission_name": "served"}, None, process=process)
    try:
        rec.on_structure([NodeInfo(0, "wait", "skill", None, skill="wait")], 0.0)
        for i in range(3):
            _tick(rec, i)
        time.sleep(FLUSH_AFTER_S + 0.05)
        _tick(rec, 3)  # 4 ticks, fewer than a batch, but the wall time passed: sent
        assert 4 < SEND_EVERY_TICKS
        deadline = time.monotonic() + 5
        meta = _get(url + "api/meta")
        while meta["ticks"] < 4 and time.monotonic() < deadline:
            time.sleep(0.02)
            meta = _get(url + "api/meta")
        assert meta["live"] and meta["running"] and meta["last_tick"] == 3 and meta["mission"] == "served", meta
        state = _get(url + "api/state?tick=2")
        assert state["nodes"][0]["feedback"] == "waited 2" and state["blackboard"]["count"] == "2", state
        stats = _get(url + "api/stats")
        assert stats["feed_ticks"] == 4  # kept in the log process (its /api/stats)
        rec.close({"status": "SUCCESS"})
        assert process.answer(30) == ("switched",)  # the written log is served from now on
        meta = _get(url + "api/meta")
        assert meta["source"] == "log" and meta["path"] == str(log) and meta["outcome"]["status"] == "SUCCESS"
    finally:
        process.close()
    assert not process.proc.is_alive() and process.viewer_failure is None
