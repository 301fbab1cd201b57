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
