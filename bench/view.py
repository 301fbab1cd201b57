"""Benchmark of ``reparto view``: opening a one-hour log, seeking in it, and
the cost of a live view on a mission.

Prints one JSON object: {"view": {...}}. ``--live-only``: the live figures only.

* ``open_s_1h``: a one-hour log (72 000 ticks at 20 Hz, a synthetic
  delivery written through the real recorder, with camera frames) served by
  ``reparto view`` in its own process; from the page's request to the first
  tick drawn (every panel), in headless Chromium. ``server_ready_s_1h``:
  from starting ``reparto view`` to its printing the URL (imports, opening
  the log through its index).
* ``seek_ms_p95``: on that page, ``SEEKS`` random ticks (seeded): from the
  scrub to every panel redrawn (the page's own ``seek``, measured in the
  page with ``performance.now()``), 95th percentile; ``seek_ms_p50`` the
  median. Measured after the timeline (read in the background) arrived.
* ``live_overhead_fraction``: ``reparto run missions/deliver_parcel.yaml
  --view --speed max`` with a page following it, against the same run
  without ``--view``, mission wall time; ``PAIRS`` alternating rounds, the
  fastest of each kind (noise on a shared machine only adds time).
  ``live_overhead_fraction_no_page``: the same with no page open (the
  feed and the server alone; the difference is the browser's drawing,
  which shares the machine's cores with the mission).
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REPARTO = str(Path(sys.executable).with_name("reparto"))
CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
SEEKS = 60
PAIRS = 2
MISSION = ROOT / "missions" / "deliver_parcel.yaml"


def one_hour_log(path: str) -> int:
    from reparto.framework.log.synthetic import record_synthetic

    _nodes, records = record_synthetic(path, seed=1, parcels=6, drive_ticks=5900, frames=True)
    return len(records)


def wait_for_url(proc: subprocess.Popen, timeout_s: float = 120.0) -> str:
    deadline = time.monotonic() + timeout_s
    for line in proc.stdout:  # type: ignore[union-attr]
        m = re.match(r"viewer: (http://\S+)", line)
        if m:
            return m.group(1)
        if time.monotonic() > deadline:
            break
    raise RuntimeError("reparto view printed no URL")


def stop(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


def bench_log(browser, log: str) -> dict:
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [REPARTO, "view", log, "--port", "0", "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        url = wait_for_url(proc)
        ready_s = time.perf_counter() - t0
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        t1 = time.perf_counter()
        page.goto(url)
        page.wait_for_selector("body[data-tick]", timeout=60_000)
        open_s = time.perf_counter() - t1
        page.wait_for_function("document.getElementById('timeline').dataset.bars > 0", timeout=300_000)
        first, last = (int(v) for v in page.evaluate("[view.meta.first_tick, view.meta.last_tick]"))
        rng = random.Random(0)
        ticks = [rng.randint(first, last) for _ in range(SEEKS)]
        times = page.evaluate(
            """async (ticks) => {
            const out = [];
            for (const t of ticks) {
                const t0 = performance.now();
                await seek(t);
                if (Number(document.body.dataset.tick) !== t) throw new Error(`tick ${t} not drawn`);
                out.push(performance.now() - t0);
            }
            return out;
        }""",
            ticks,
        )
        page.close()
    finally:
        stop(proc)
    times.sort()
    return {
        "open_s_1h": round(open_s, 3),
        "server_ready_s_1h": round(ready_s, 2),
        "seek_ms_p95": round(times[int(0.95 * (len(times) - 1))], 1),
        "seek_ms_p50": round(times[len(times) // 2], 1),
        "seeks": len(times),
        "log_ticks_1h": last - first + 1,
    }


def mission_wall_s(browser, view: bool, log: str, page_open: bool = True) -> float:
    cmd = [REPARTO, "run", str(MISSION), "--seed", "0", "--log", log, "--no-report", "--quiet"]
    if view:
        cmd += ["--view", "--speed", "max", "--port", "0", "--no-browser"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    page = None
    out = ""
    try:
        if view:
            url = wait_for_url(proc)
            if page_open:
                page = browser.new_page(viewport={"width": 1400, "height": 900})
                page.goto(url)  # the page follows the mission as it starts
            for line in proc.stdout:  # type: ignore[union-attr]
                out += line
                if "(Ctrl-C to stop)" in line:
                    break
            out += stop(proc)
        else:
            out, _ = proc.communicate(timeout=600)
    finally:
        if page is not None:
            page.close()
        if proc.poll() is None:
            proc.kill()
    m = re.search(r"wall time ([0-9.]+) s", out)
    if not m or "SUCCESS" not in out:
        raise RuntimeError(f"mission did not succeed: {out[-500:]}")
    return float(m.group(1))


def main(argv: list[str]) -> None:
    from playwright.sync_api import sync_playwright

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        if "--live-only" not in argv:
            log = os.path.join(tmp, "hour.mcap")
            t0 = time.perf_counter()
            one_hour_log(log)
            out["make_1h_log_s"] = round(time.perf_counter() - t0, 1)
            out.update(bench_log(browser, log))
        runs: dict[str, list[float]] = {"plain": [], "view": [], "view_no_page": []}
        for i in range(PAIRS):
            kinds = ["plain", "view", "view_no_page"]
            for kind in kinds if i % 2 == 0 else kinds[::-1]:
                runs[kind].append(
                    mission_wall_s(
                        browser, kind != "plain", os.path.join(tmp, f"{kind}{i}.mcap"), page_open=kind == "view"
                    )
                )
        browser.close()
    plain, view, no_page = min(runs["plain"]), min(runs["view"]), min(runs["view_no_page"])
    out.update(
        live_overhead_fraction=round((view - plain) / plain, 4),
        live_overhead_fraction_no_page=round((no_page - plain) / plain, 4),
        live_wall_s=runs["view"],
        live_no_page_wall_s=runs["view_no_page"],
        plain_wall_s=runs["plain"],
    )
    print(json.dumps({"view": out}))


if __name__ == "__main__":
    main(sys.argv[1:])
