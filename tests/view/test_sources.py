"""The viewer's data without a browser: a log and a live run give the page
the same thing; bad input to ``reparto view`` is one line and exit 2."""

from __future__ import annotations

import json
import socket
import urllib.request

import pytest
from _scripted_delivery import delivery_site, run_delivery
from reparto.framework.cli import main
from reparto.framework.log.analysis import attempts
from reparto.framework.log.recorder import McapRecorder
from reparto.framework.observer import TickObserver
from reparto.framework.view.live import LiveFeed, LiveSource
from reparto.framework.view.logsource import LogSource, timeline_of
from reparto.framework.view.model import Timeline
from reparto.framework.view.server import ViewServer


class _Records(TickObserver):
    needs_telemetry = False

    def __init__(self):
        self.nodes, self.records = [], []

    def on_structure(self, nodes, t_s):
        self.nodes = list(nodes)

    def on_tick(self, record, telemetry, blackboard):
        self.records.append(record)


@pytest.fixture(scope="module")
def recorded_and_live(tmp_path_factory):
    """One run of the scripted delivery watched at once by the recorder and a
    LiveFeed (which selects each tick as the log does and keeps it through
    :meth:`LiveFeed.on_logged`, the path the log process feeds it by)."""
    path = tmp_path_factory.mktemp("view") / "log.mcap"
    site = delivery_site(2)
    rec = McapRecorder(path, {"mission_name": "synthetic", "seed": "2"}, site, threaded=False)
    feed = LiveFeed(site)
    kept = _Records()
    run_delivery([rec, feed, kept], seed=2, parcels=1, drive_ticks=400, frames=True, fail_last_place=True)
    source = LogSource(str(path))
    yield path, kept.nodes, kept.records, source, LiveSource(feed, "synthetic")
    source.close()


def test_a_log_and_a_live_run_give_the_page_the_same_states(recorded_and_live):
    _path, nodes, records, log, live = recorded_and_live
    assert log.meta()["nodes"] == live.meta()["nodes"] and len(log.meta()["nodes"]) == len(nodes)
    assert (log.first_tick, log.last_tick) == (0, len(records) - 1)
    for tick in (0, 7, 61, 100, 555, len(records) - 1):
        a, b = log.state(tick), live.state(tick)
        for key in ("tick", "t_s", "root_status", "nodes", "writes", "camera_t"):
            assert a[key] == b[key], (tick, key)
        assert a["blackboard"] == b["blackboard"], tick  # the log's compact values, on both
        assert a["world"] == b["world"], tick  # every channel: poses, particles, scan, route, obstacles, parcels
    assert any(log.state(t)["world"]["particles"] for t in (61, 100, 555))  # the comparison saw clouds
    assert log.state(len(records) - 1)["root_status"] == "FAILURE"
    assert log.timeline() == live.timeline()


def test_the_timeline_holds_every_attempt_and_the_failures(recorded_and_live):
    path, nodes, records, log, _live = recorded_and_live
    tl = log.timeline()
    expected = attempts(records)
    assert [(b[0], b[1], b[2], b[5]) for b in tl["bars"]] == [
        (a.node, a.start_tick, a.end_tick, a.result) for a in expected
    ]
    by_name = {n.id: n.name for n in nodes}
    failed = [by_name[m["node"]] for m in tl["markers"] if m["kind"] == "failure"]
    assert "align_0" in failed and "place_0" in failed and "mission" in failed
    assert timeline_of(str(path)) == tl


def test_localization_lost_is_marked_only_after_a_fix():
    from reparto.framework.ticks import NodeInfo, TickRecord

    # the key of kind "localized" is the one followed (a remapped port), not a key that is only named so
    tl = Timeline([NodeInfo(0, "root", "skill", None, kinds={"fix_ok": "localized"})])
    for i, value in enumerate([False, False, True, True, False, True]):
        tl.add(TickRecord(i, i * 0.1, "RUNNING", (), {"fix_ok": value, "localized": not value}))
    assert [(m["kind"], m["tick"]) for m in tl.json()["markers"]] == [("lost", 4)]


def test_a_state_is_read_through_the_index_not_the_whole_file(recorded_and_live):
    path, _nodes, records, _log, _live = recorded_and_live
    source = LogSource(str(path))
    try:
        opened = source.reader.chunks_read
        state = source.state(len(records) // 2)
        read = source.reader.chunks_read - opened
        total = len(source.reader._reader.get_summary().chunk_indexes)
        assert state["world"]["est"] is not None and state["world"]["scan"] is not None
        assert total >= 8 and 1 <= read <= total // 2, (total, read)
    finally:
        source.close()


def test_the_cached_reader_answers_as_the_log_reader_does(recorded_and_live):
    import itertools
    import random

    from reparto.framework.log.reader import LogReader
    from reparto.framework.view.logsource import CachedReader

    path, _nodes, records, _log, _live = recorded_and_live
    plain, cached = LogReader(str(path)), CachedReader(str(path), chunks=2)
    rng = random.Random(0)
    topics = ["/tree/ticks", "/blackboard", "/robot/pose", "/route", "/tf", "/scan", "/camera/wrist", "/log"]
    end_ns = int(records[-1].t_s * 1e9)
    try:
        for _ in range(60):
            t = rng.randint(0, end_ns)
            chosen = rng.sample(topics, rng.randint(1, 4))
            reverse = rng.random() < 0.5
            lo, hi = (None, t) if reverse else (t, t + rng.randint(0, 3 * 10**9))
            a = list(itertools.islice(cached.raw(chosen, lo, hi, reverse), 400))
            b = list(itertools.islice(plain.raw(chosen, lo, hi, reverse), 400))
            assert a == b, (chosen, lo, hi, reverse)
        assert [r.tick for r in cached.ticks()] == [r.tick for r in records]
    finally:
        plain.close()
        cached.close()


def test_the_server_answers_on_loopback_and_rejects_bad_numbers(recorded_and_live):
    _path, nodes, records, log, _live = recorded_and_live
    server = ViewServer(log, port=0)
    url = server.start()
    try:
        assert url.startswith("http://127.0.0.1:") and all(a[0] == "127.0.0.1" for a in server._runner.addresses)
        meta = json.load(urllib.request.urlopen(url + "api/meta"))
        assert len(meta["nodes"]) == len(nodes) and meta["outcome"]["status"] == "FAILURE"
        state = json.load(urllib.request.urlopen(url + "api/state?t=1.0"))
        assert state["tick"] == 20
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(url + "api/state?tick=abc")
        assert err.value.code == 400
        page = urllib.request.urlopen(url).read().decode()
        assert "/static/viewer.js" in page and "http" not in page.replace("http://www.w3.org", "")  # no CDN
    finally:
        server.stop()


def test_view_of_a_file_that_is_not_a_log_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "notes.mcap"
    bad.write_text("hello")
    assert main(["view", str(bad), "--no-browser", "--port", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{bad}:1:1: error: not an MCAP file (bad magic bytes)"]


def test_view_on_a_port_in_use_is_one_line_naming_it_and_exit_2(recorded_and_live, capsys):
    path = recorded_and_live[0]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["view", str(path), "--no-browser", "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"cannot listen on 127.0.0.1:{port}: already in use" in err[0]
    assert err[0].startswith("--port:1:1: error:")


def test_run_view_on_a_port_in_use_is_one_line_naming_it_before_the_world_is_built(capsys, monkeypatch):
    import multiprocessing

    from reparto.framework.launch import MissionRun

    def no_world(self, warm_renderer=True):
        raise AssertionError("the world was built")

    monkeypatch.setattr(MissionRun, "make_backend", no_world)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]  # the log process is told to listen there, and cannot
        code = main(["run", "missions/navigate.yaml", "--view", "--no-browser", "--port", str(port), "--no-log"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"--port:1:1: error: cannot listen on 127.0.0.1:{port}: already in use")
    assert multiprocessing.active_children() == []  # the log process ended with it


def test_run_rejects_a_bad_speed_before_building_the_world(capsys):
    assert main(["run", "missions/navigate.yaml", "--speed", "fast", "--no-log"]) == 2
    assert capsys.readouterr().err.strip() == "--speed:1:1: error: expected a positive number or 'max', got 'fast'"


def test_reparto_view_prints_its_url_serves_the_log_and_stops_on_ctrl_c(recorded_and_live):
    import re
    import signal
    import subprocess
    import sys
    from pathlib import Path

    path = recorded_and_live[0]
    exe = Path(sys.executable).with_name("reparto")
    proc = subprocess.Popen(
        [str(exe), "view", str(path), "--port", "0", "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        m = re.fullmatch(r"viewer: (http://127\.0\.0\.1:\d+/)\n", line)
        assert m, line
        meta = json.load(urllib.request.urlopen(m.group(1) + "api/meta", timeout=30))
        assert meta["mission"] == "synthetic" and meta["source"] == "log"
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0 and "Traceback" not in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def _bad_logs():
    """tests/log/bad_logs.py, the corpus of damaged logs (not a package)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("bad_logs", Path(__file__).parent.parent / "log" / "bad_logs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_chunk_damaged_mid_log_is_read_around_with_a_warning_on_page_and_terminal(
    recorded_and_live, tmp_path, capsys
):
    from reparto.framework.log.reader import LogReader

    bad_logs = _bad_logs()
    path, _nodes, records, _log, _live = recorded_and_live
    damaged = tmp_path / "damaged.mcap"
    bad_logs.chunk_damaged_mid_file(path, damaged)
    chunk = bad_logs._chunks(damaged)[len(bad_logs._chunks(damaged)) // 2]
    source = LogSource(str(damaged))
    server = ViewServer(source, port=0)
    url = server.start()
    try:
        assert source.warnings == [] and source.reader.indexed  # the summary is intact: the damage is found later
        mid = (chunk.message_start_time + chunk.message_end_time) / 2e9
        tick = source.tick_near(mid)
        state = json.load(urllib.request.urlopen(f"{url}api/state?tick={tick}"))
        assert state["warnings"] and "damaged" in state["warnings"][0] and "sequentially" in state["warnings"][0]
        assert json.load(urllib.request.urlopen(url + "api/meta"))["warnings"] == state["warnings"]
        with LogReader(str(damaged)) as plain:  # read around the damage as the CLI's reader does
            readable = [r.tick for r in plain.ticks()]
        assert tick not in readable and state["tick"] == max(t for t in readable if t < tick)  # lost: the one before
        for t in (records[0].tick, records[-1].tick):
            assert json.load(urllib.request.urlopen(f"{url}api/state?tick={t}"))["tick"] == t
    finally:
        server.stop()
        source.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == state["warnings"] and err[0].startswith(f"{damaged}: warning: a chunk of the log is damaged"), err
