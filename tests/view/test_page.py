"""The viewer page in a real browser: Debian's Chromium, headless, driven by
Playwright. One log server, one live server and one browser for the module.

Screenshots go to ``$REPARTO_SCREENSHOTS`` when set (docs/viewer.md's come
from there), else to the test's temporary folder.
"""

from __future__ import annotations

import os
import shutil
import threading
import time
from pathlib import Path

import pytest
from _scripted_delivery import record_delivery
from reparto.framework.log.process import LogProcess, ViewRecorder
from reparto.framework.mission import parse_mission
from reparto.framework.registry import Registry
from reparto.framework.runner import Runner
from reparto.framework.view.logsource import LogSource
from reparto.framework.view.server import ViewServer

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]

pytestmark = pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="needs Debian's chromium (make test installs it)")


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> Path:
    where = os.environ.get("REPARTO_SCREENSHOTS")
    path = Path(where) if where else tmp_path_factory.mktemp("screenshots")
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture(scope="module")
def failing_log(tmp_path_factory):
    """A scripted delivery whose align fails once (retried) and whose place fails."""
    path = tmp_path_factory.mktemp("page") / "log.mcap"
    nodes, records = record_delivery(path, seed=3, parcels=1, drive_ticks=120, frames=True, fail_last_place=True)
    return str(path), nodes, records


@pytest.fixture(scope="module")
def server(failing_log):
    source = LogSource(failing_log[0])
    s = ViewServer(source, port=0)
    s.start()
    yield s
    s.stop()
    source.close()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    pg = context.new_page()
    pg.errors = []
    pg.on("console", lambda m: pg.errors.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    yield pg
    context.close()


def open_at(page, url: str, tick: int | None = None) -> None:
    page.goto(url)
    page.wait_for_selector("body[data-tick]")
    if tick is not None:
        seek(page, tick)


def seek(page, tick: int) -> None:
    page.evaluate(
        "t => { const s = document.getElementById('scrubber'); s.value = t; s.dispatchEvent(new Event('input')); }",
        tick,
    )
    page.wait_for_function("t => document.body.dataset.tick == String(t)", arg=tick)


def status_of(page, node_id: int) -> str:
    return page.get_attribute(f"svg .node[data-id='{node_id}']", "data-status")


def test_the_page_draws_every_node_and_the_log_at_a_shared_time(page, server, failing_log, shots):
    _path, nodes, records = failing_log
    page.goto(server.url + "#t=3.00")
    page.wait_for_selector("body[data-tick]")
    assert page.locator("svg .node").count() == len(nodes)
    assert page.get_attribute("body", "data-tick") == "60"  # #t=3.00 at 20 Hz
    page.wait_for_function("document.querySelectorAll('#blackboard tr').length > 3")
    page.wait_for_function("document.getElementById('timeline').dataset.bars > 0")
    page.screenshot(path=str(shots / "viewer_log.png"))
    assert page.errors == []


def test_at_the_failing_tick_the_failure_chain_is_drawn_failed(page, server, failing_log, shots):
    _path, nodes, records = failing_log
    by_name = {n.name: n.id for n in nodes}
    open_at(page, server.url, records[-1].tick)
    chain = ["mission", "deliver_0", "place_0"]
    assert [status_of(page, by_name[n]) for n in chain] == ["FAILURE"] * 3
    assert status_of(page, by_name["pick_0"]) == "idle"
    assert page.locator("svg path.edge.FAILURE").count() == 2  # mission->deliver_0->place_0
    assert page.inner_text("#outcome").startswith("FAILURE")
    feedback = page.text_content(f"svg .node[data-id='{by_name['place_0']}'] .feedback")
    assert "marker not found" in feedback
    page.click(f"svg .node[data-id='{by_name['place_0']}']")
    page.wait_for_selector("#details:not([hidden]) .history li")
    assert "failure" in page.inner_text("#details .history")
    page.screenshot(path=str(shots / "viewer_failure.png"))
    # the retried align: the first failure is a marker the keyboard jumps to
    page.keyboard.press("Home")
    page.wait_for_function("document.body.dataset.tick == '0'")
    page.keyboard.press("]")
    page.wait_for_function("document.body.dataset.tick != '0'")
    first_failure = int(page.get_attribute("body", "data-tick"))
    align = next(r.tick for r in records for v in r.nodes if v.id == by_name["align_0"] and v.status == "FAILURE")
    assert first_failure == align and status_of(page, by_name["align_0"]) == "FAILURE"
    assert page.errors == []


def test_scrubbing_moves_the_drawn_robot(page, server, failing_log):
    _path, _nodes, records = failing_log
    driving = [r.tick for r in records if "robot_pose_est" in r.blackboard]
    a, b = driving[len(driving) // 4], driving[len(driving) // 2]
    open_at(page, server.url, a)
    at_a = page.get_attribute("#map", "data-robot"), page.evaluate("document.getElementById('map').toDataURL()")
    seek(page, b)
    at_b = page.get_attribute("#map", "data-robot"), page.evaluate("document.getElementById('map').toDataURL()")
    assert at_a[0] and at_b[0] and at_a[0] != at_b[0]
    assert at_a[1] != at_b[1]  # and the pixels changed
    page.keyboard.press("ArrowRight")
    page.wait_for_function("t => document.body.dataset.tick == String(t)", arg=b + 1)
    assert page.errors == []


def test_a_live_run_page_follows_the_mission_then_shows_its_log(browser, shots, tmp_path):
    mission = parse_mission(
        "mission: live\nrun: {tick_hz: 20}\ntree:\n  sequence:\n    children:\n"
        "      - wait: {name: first, seconds: 1.5}\n      - wait: {name: second, seconds: 1.5}\n"
        "      - wait: {name: third, seconds: 1.5}\n"
    )
    # as reparto run --view: the log writer's process serves the page from the ticks it logs
    process = LogProcess()
    url = process.serve("127.0.0.1", 0, "live")
    log = tmp_path / "live.mcap"
    recorder = ViewRecorder(log, {"mission_name": "live"}, None, process=process)
    runner = Runner(mission, Registry(), None, observers=[recorder], realtime=True)
    done = {}
    thread = threading.Thread(target=lambda: done.setdefault("outcome", runner.run()))
    thread.start()
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    page = context.new_page()
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        time.sleep(0.8)  # opened mid-run: the history so far, then the new ticks
        page.goto(url)
        page.wait_for_selector("body[data-tick]")
        assert page.locator("svg .node").count() == 4
        first = int(page.get_attribute("body", "data-tick"))
        page.wait_for_function("t => Number(document.body.dataset.tick) >= t + 10", arg=first, timeout=5000)
        assert thread.is_alive() and page.inner_text("#outcome").startswith("RUNNING")
        page.screenshot(path=str(shots / "viewer_live.png"))
        thread.join(10)
        page.wait_for_function("document.getElementById('outcome').textContent.startsWith('SUCCESS')", timeout=5000)
        assert done["outcome"].status == "SUCCESS"
        # after the run the log process serves the written log; the open page reloads it and still seeks
        assert process.answer(30) == ("switched",)
        page.wait_for_function("p => document.getElementById('source').textContent === p", arg=str(log))
        seek(page, 15)
        assert status_of(page, 1) == "RUNNING"  # "first" waits 1.5 s: still running at tick 15
        assert errors == []
    finally:
        context.close()
        thread.join(10)
        process.close()
