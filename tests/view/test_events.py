"""Scene events (kidnap, obstacle added or removed) in the log's /events
channel and as markers on the viewer's timeline, from a written log and
from a live run alike, and drawn by the page (which also gets the robot
model's footprint)."""

from __future__ import annotations

import os
import shutil

import pytest
from reparto.framework.log.events import DueEvents, event_record
from reparto.framework.log.reader import LogReader
from reparto.framework.log.recorder import McapRecorder
from reparto.framework.scene import load_scene
from reparto.framework.sim.youbot import urdf_path
from reparto.framework.ticks import NodeInfo, NodeTick, TickRecord
from reparto.framework.view.live import LiveFeed, LiveSource
from reparto.framework.view.logsource import LogSource
from reparto.framework.view.server import ViewServer

DT_S = 0.1


class _Done:
    status = "SUCCESS"

    def as_dict(self):
        return {"status": "SUCCESS", "reason": ""}


@pytest.fixture(scope="module")
def kidnap_run(tmp_path_factory):
    """scenes/office_kidnap.yaml's events (kidnap at 20 s, crate added at 30 s,
    removed at 90 s) seen by a run of 92 s: a recorder and a live feed."""
    scene = load_scene("scenes/office_kidnap.yaml")
    path = tmp_path_factory.mktemp("events") / "log.mcap"
    nodes = [NodeInfo(0, "wait", "skill", None, skill="wait")]
    rec = McapRecorder(
        path, {"mission_name": "events", "seed": "0"}, threaded=False, scene=scene, robot_urdf=urdf_path()
    )
    feed = LiveFeed(scene_events=scene.events)
    for obs in (rec, feed):
        obs.on_structure(nodes, 0.0)
    for i in range(round(92 / DT_S) + 1):
        record = TickRecord(i, round(i * DT_S, 6), "RUNNING", (NodeTick(0, "RUNNING"),))
        for obs in (rec, feed):
            obs.on_tick(record, None, {})
    for obs in (rec, feed):
        obs.on_close(_Done())
    return scene, path, feed


def test_due_events_come_once_in_time_order():
    scene = load_scene("scenes/office_kidnap.yaml")
    due = DueEvents(reversed(scene.events))
    assert len(due) == 3 and due.pop_due(19.9) == []
    assert [e.kind for e in due.pop_due(35.0)] == ["kidnap", "add_obstacle"]
    assert due.pop_due(35.0) == [] and [e.kind for e in due.pop_due(1e9)] == ["remove_obstacle"] and len(due) == 0


def test_the_log_records_each_event_at_its_first_tick(kidnap_run):
    scene, path, _feed = kidnap_run
    with LogReader(str(path)) as r:
        events = [body for _t, body in r.decoded("/events")]
    assert [(e["kind"], e["tick"], e["t_s"]) for e in events] == [
        ("kidnap", 200, 20.0),
        ("add_obstacle", 300, 30.0),
        ("remove_obstacle", 900, 90.0),
    ]
    assert events[0]["pose"][:2] == [8.5, 4.0] and events[0]["text"] == "kidnap: robot put at (8.50, 4.00) m"
    assert events[1]["name"] == "crate" and events[1]["text"] == "obstacle crate added"
    assert events[2]["source"].startswith(str(scene.path)) and events == [
        event_record(e["tick"], e["t_s"], ev) for e, ev in zip(events, scene.events, strict=True)
    ]


def test_a_log_and_a_live_run_mark_the_same_events(kidnap_run):
    _scene, path, feed = kidnap_run
    log = LogSource(str(path))
    try:
        tl_log, tl_live = log.timeline(), LiveSource(feed).timeline()
    finally:
        log.close()
    marks = [(m["event"], m["tick"], m["text"]) for m in tl_log["markers"] if m["kind"] == "event"]
    assert [m[:2] for m in marks] == [("kidnap", 200), ("add_obstacle", 300), ("remove_obstacle", 900)]
    assert tl_log == tl_live


CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="needs Debian's chromium (make test installs it)")
def test_the_page_draws_the_events_on_the_timeline(kidnap_run):
    from playwright.sync_api import sync_playwright

    _scene, path, _feed = kidnap_run
    source = LogSource(str(path))
    server = ViewServer(source, port=0)
    server.start()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"])
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server.url)
            page.wait_for_function("(document.getElementById('timeline').dataset.events || '') !== ''")
            drawn = page.get_attribute("#timeline", "data-events")
            box = page.locator("#timeline").bounding_box()
            tl = page.evaluate("view.tl")  # where the page put 20 s: the kidnap's tooltip is there
            x = tl["left"] + (20.0 - tl["t0"]) / (tl["t1"] - tl["t0"]) * (tl["right"] - tl["left"])
            page.mouse.move(box["x"] + x, box["y"] + 40)
            tip = page.get_attribute("#timeline", "title")
            drawn_footprint = page.evaluate("view.meta.footprint")
            browser.close()
    finally:
        server.stop()
        source.close()
    assert drawn == "kidnap@200 add_obstacle@300 remove_obstacle@900"
    assert "20.00 s: kidnap: robot put at (8.50, 4.00) m" in tip
    assert drawn_footprint == source.footprint and len(drawn_footprint) == 4  # the robot model's, for the map
    assert errors == []
