"""``reparto run --view`` end to end, through the CLI: the page's API
follows the mission while it runs, serves the written log after it ends,
and Ctrl-C then stops the server with the mission's own exit code."""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

pytestmark = [pytest.mark.world, pytest.mark.slow]

REPO = Path(__file__).parents[2]


def _lines(stream, into: queue.Queue) -> None:
    for line in stream:
        into.put(line)


def _wait_line(lines: queue.Queue, prefix: str, seen: list[str], timeout_s: float = 120) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=1)
        except queue.Empty:
            continue
        seen.append(line)
        if line.startswith(prefix):
            return line
    pytest.fail(f"no line starting {prefix!r} in:\n" + "".join(seen))


def _get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.loads(r.read())


def test_run_view_follows_the_mission_then_serves_its_log(tmp_path):
    log = tmp_path / "log.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "reparto.framework.cli", "run", "missions/navigate.yaml", "--log", str(log)]
        + ["--no-report", "--view", "--no-browser", "--port", "0", "--speed", "4"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(proc.stdout, lines), daemon=True).start()
    seen: list[str] = []
    try:
        url = _wait_line(lines, "viewer: http://", seen).split()[1]
        assert url.startswith("http://127.0.0.1:")  # loopback unless asked
        # live: the tick range grows while the mission runs
        meta = _get(url + "api/meta")
        assert meta["live"] and meta["mission"] == "navigate"
        deadline = time.monotonic() + 60
        while (meta.get("last_tick") or 0) < 20 and time.monotonic() < deadline:
            time.sleep(0.2)
            meta = _get(url + "api/meta")
        first = meta["last_tick"]
        time.sleep(1.0)
        later = _get(url + "api/meta")
        assert later["running"] and later["last_tick"] > first, (first, later["last_tick"])
        # the run ends: the outcome printed, then the written log served until Ctrl-C
        _wait_line(lines, "mission 'navigate': ", seen)
        _wait_line(lines, "viewer: ", seen)
        meta = _get(url + "api/meta")
        assert not meta["live"] and meta["path"] == str(log) and meta["indexed"]
        assert meta["outcome"]["status"] == "SUCCESS"
        state = _get(url + f"api/state?tick={first}")
        assert state["tick"] == first
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0  # the mission's outcome, not the server's stop
    finally:
        proc.kill()
        proc.wait()
    assert not any("Traceback" in line for line in seen)


def _run_view(tmp_path, *extra: str, env: dict | None = None) -> tuple[subprocess.Popen, queue.Queue]:
    """``reparto run missions/navigate.yaml --view`` on a free loopback port, its lines read as they come."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "reparto.framework.cli", "run", str(REPO / "missions" / "navigate.yaml"), "--no-report"]
        + ["--view", "--no-browser", "--port", "0", *extra],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(proc.stdout, lines), daemon=True).start()
    return proc, lines


BREAK_VIEW = """import os
which = os.environ.get("REPARTO_TEST_BREAK_VIEW")
if which:  # a bug in the viewer, in every process of the run (the page is served from the log process)
    from reparto.framework.view import live, logsource

    def broken(self, tick):
        raise ValueError("no state for you")

    (live.LiveSource if which == "live" else logsource.LogSource).state = broken
"""


def _broken_view(tmp_path, which: str) -> dict:
    """An environment whose processes' view cannot build a state of ``which``
    source (a ``sitecustomize`` on PYTHONPATH: test-only, the product has no hook)."""
    import os

    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(BREAK_VIEW)
    return os.environ | {"PYTHONPATH": str(hook), "REPARTO_TEST_BREAK_VIEW": which}


def _state_fails(url: str, tick: int) -> None:
    with pytest.raises(urllib.error.HTTPError) as err:
        _get(url + f"api/state?tick={tick}")
    assert err.value.code == 500


def _wait_ticks(url: str, ticks: int) -> dict:
    deadline = time.monotonic() + 60
    meta = _get(url + "api/meta")
    while (meta.get("last_tick") or 0) < ticks and time.monotonic() < deadline:
        time.sleep(0.1)
        meta = _get(url + "api/meta")
    return meta


def test_run_view_no_log_serves_the_run_and_writes_no_file(tmp_path):
    proc, lines = _run_view(tmp_path, "--no-log", "--speed", "8")
    seen: list[str] = []
    try:
        url = _wait_line(lines, "viewer: http://", seen).split()[1]
        meta = _wait_ticks(url, 10)
        assert meta["live"] and meta["running"] and meta["path"] == ""
        _wait_line(lines, "mission 'navigate': SUCCESS", seen)
        _wait_line(lines, "viewer: http://", seen)  # "... (Ctrl-C to stop)": the run is over
        meta = _get(url + "api/meta")  # no log to switch to: the live view stays, the run's end on it
        assert meta["live"] and not meta["running"] and meta["outcome"]["status"] == "SUCCESS"
        assert _get(url + f"api/state?tick={meta['last_tick']}")["root_status"] == "SUCCESS"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        proc.kill()
        proc.wait()
    assert list(tmp_path.iterdir()) == [] and not any(line.startswith("  log:") for line in seen)


def test_a_viewer_failure_during_the_run_ends_it_as_error(tmp_path):
    log = tmp_path / "log.mcap"
    proc, lines = _run_view(tmp_path, "--log", str(log), "--speed", "8", env=_broken_view(tmp_path, "live"))
    seen: list[str] = []
    try:
        url = _wait_line(lines, "viewer: http://", seen).split()[1]
        _wait_ticks(url, 5)
        _state_fails(url, 1)  # the log process's server fails answering: it tells the mission's process
        line = _wait_line(lines, "mission 'navigate': ", seen)
        assert line.startswith("mission 'navigate': ERROR") and "no state for you" in line, line
        _wait_line(lines, "viewer: http://", seen)  # "... (Ctrl-C to stop)": the run is over
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 3
    finally:
        proc.kill()
        proc.wait()
    from reparto.framework.log import LogReader

    with LogReader(str(log)) as written:
        assert written.outcome["status"] == "ERROR" and "no state for you" in written.outcome["reason"]
    assert any("viewer: error: answering /api/state: ValueError: no state for you" in s for s in seen), seen


def test_a_viewer_failure_after_the_run_makes_the_exit_3(tmp_path):
    log = tmp_path / "log.mcap"
    proc, lines = _run_view(tmp_path, "--log", str(log), "--speed", "max", env=_broken_view(tmp_path, "log"))
    seen: list[str] = []
    try:
        url = _wait_line(lines, "viewer: http://", seen).split()[1]
        assert _wait_line(lines, "mission 'navigate': ", seen).startswith("mission 'navigate': SUCCESS")
        _wait_line(lines, "viewer: http://", seen)  # "... (Ctrl-C to stop)": the run is over
        _state_fails(url, 5)  # the written log's source fails: the run was a success, the viewer not
        _wait_line(lines, "viewer: error: answering /api/state", seen, timeout_s=10)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 3
    finally:
        proc.kill()
        proc.wait()


def test_a_killed_run_leaves_its_log_finalized_and_stops_serving(tmp_path):
    from reparto.framework.log import LogReader

    log = tmp_path / "log.mcap"
    proc, lines = _run_view(tmp_path, "--log", str(log), "--speed", "4")
    seen: list[str] = []
    try:
        url = _wait_line(lines, "viewer: http://", seen).split()[1]
        _wait_ticks(url, 40)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 30
    refused = False
    while time.monotonic() < deadline and not refused:  # the log process sees its parent gone: it stops serving
        try:
            _get(url + "api/meta")
            time.sleep(0.2)
        except (urllib.error.URLError, ConnectionError):
            refused = True
    assert refused, "the log process still serves after its parent died"
    with LogReader(str(log)) as written:
        assert written.indexed and written.outcome["status"] == "INTERRUPTED" and "died" in written.outcome["reason"]
        assert written.last_tick() >= 20
