"""Benchmark of ``reparto view``: opening a one-hour log, seeking in it, and
the cost of a live view on a mission.

Prints one JSON object: {"view": {...}}. ``--live-only``: the live figures only.

* ``open_s_1h``: a one-hour log (72 000 ticks at 20 Hz of the scripted
  delivery, bench/_scripted_delivery.py: the real runner ticking scripted
  skills on a world stub; written through the real recorder, with camera frames) served by
  ``reparto view`` in its own process; from the page's request to the first
  tick drawn (every panel), in headless Chromium. ``server_ready_s_1h``:
  from starting ``reparto view`` to its printing the URL (imports, opening
  the log through its index).
* ``seek_ms_p95``: on that page, ``SEEKS`` random ticks (seeded): from the
  scrub to every panel redrawn (the page's own ``seek``, measured in the
  page with ``performance.now()``), 95th percentile; ``seek_ms_p50`` the
  median. Measured after the timeline (read in the background) arrived.
* ``live_overhead_fraction``: ``reparto run missions/deliver_parcel.yaml
  --seed 0 --view --speed max`` with a page following it, against the same
  run without ``--view``: the run's own wall time (``--json``, to the ms),
  median over median - 1, beside it ``_spread`` over the rounds' own pairs.
  ``--rounds N`` (default ``ROUNDS``) rounds, each one run of every kind
  (plain, page, feed) in a rotated order, so that the machine's drift
  falls on every kind alike. ``live_overhead_fraction_no_page``: the feed
  and the server with no page open. ``..._less_first_frame``: the same
  with the renderer's first frame (lavapipe compiling its pipelines, the
  same work in every kind and the noisiest part of a run on a busy
  machine) taken out of each wall. ``live_overhead_cpu_fraction``: the
  same pairs by CPU (user + system) of the run's process and its log
  process until the run's end. ``live_cpu_s``: the medians of the parts
  of a run with a page: the run's process, its log process, the view
  server's threads and the feed's ``on_tick`` inside it (``/api/stats``),
  and the browser (every Chromium process of this benchmark, from the
  page's opening to the run's end); ``live_page_heads``: the states the
  page was sent and drew. The page is opened from a blank loopback page
  in the same tab (:class:`BlankTab`), as a page already open is.
"""

from __future__ import annotations

import json
import os
import random
import re
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _stats import spread  # noqa: E402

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
ROUNDS = 5
MISSION = ROOT / "missions" / "deliver_parcel.yaml"


def one_hour_log(path: str) -> int:
    from _scripted_delivery import record_delivery  # the runner ticking scripted skills on a world stub

    _nodes, records = record_delivery(path, seed=1, parcels=6, drive_ticks=5900, frames=True)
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


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _process_cpu_s(pid: int) -> tuple[float, float]:
    """CPU seconds of a running process itself and of its children it has
    waited for (the log process): (own, children)."""
    with open(f"/proc/{pid}/stat") as f:
        stat = f.read()
    rest = stat[stat.rindex(")") + 2 :].split()
    hz = os.sysconf("SC_CLK_TCK")
    return (int(rest[11]) + int(rest[12])) / hz, (int(rest[13]) + int(rest[14])) / hz


def _browser_cpu_s() -> float:
    """CPU seconds of this process's Chromium descendants (the benchmark's
    own browser; other programs' Chromiums are not counted)."""
    parent: dict[int, int] = {}
    comm: dict[int, str] = {}
    ticks: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        pid, rest = int(entry), stat[stat.rindex(")") + 2 :].split()
        parent[pid], comm[pid] = int(rest[1]), stat[stat.index("(") + 1 : stat.rindex(")")]
        ticks[pid] = int(rest[11]) + int(rest[12])
    me, total = os.getpid(), 0
    for pid in ticks:
        p, seen = pid, 0
        while p in parent and p != me and seen < 64:
            p, seen = parent[p], seen + 1
        if p == me and comm[pid].startswith(("chrom", "headless")):
            total += ticks[pid]
    return total / os.sysconf("SC_CLK_TCK")


def _outcome(out: str) -> dict:
    """The run's ``--json`` outcome (its wall time in ms) from its output."""
    start = out.find('{\n  "status"')
    if start < 0:
        raise RuntimeError(f"the run printed no outcome: {out[-500:]}")
    outcome, _end = json.JSONDecoder().raw_decode(out[start:])
    if outcome["status"] != "SUCCESS":
        raise RuntimeError(f"mission did not succeed: {out[-500:]}")
    return outcome


class BlankTab:
    """A loopback page the benchmark's tab shows between runs, so that
    opening the viewer is a navigation within the site 127.0.0.1 (the
    renderer process is kept), not to a new site: a new site costs Chromium
    a renderer process (0.6-0.9 s of CPU here for a one-line page), the
    browser's price for a new tab, paid once, not the live view's."""

    def __init__(self):
        import http.server
        import threading

        class Blank(http.server.BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802 - the library's name
                body = b"<!doctype html><title>blank</title>"
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Blank)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join()


def mission_run(page, kind: str, log: str, blank_url: str) -> dict:
    """One ``reparto run`` of the delivery, seed 0: ``kind`` "plain" (no
    view), "page" (``--view --speed max`` with the page following it) or
    "feed" (``--view --speed max``, no page open). Its wall time (the run's
    own, to the ms), the CPU of its process and of its log process, the
    server's and the feed's CPU (``/api/stats``), the browser's CPU and the
    heads the page drew, all until the run's end."""
    cmd = [REPARTO, "run", str(MISSION), "--seed", "0", "--log", log, "--no-report", "--quiet", "--json"]
    if kind != "plain":
        cmd += ["--view", "--speed", "max", "--port", "0", "--no-browser"]
        if kind == "page":
            page.goto(blank_url)
    cpu0 = _children_cpu_s()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    row: dict = {"heads": 0, "browser_cpu_s": 0.0}
    out = ""
    try:
        if kind == "plain":
            out, _ = proc.communicate(timeout=600)
            row["cpu_s"] = _children_cpu_s() - cpu0  # the run and its log process
        else:
            url = wait_for_url(proc)
            if kind == "page":
                browser0 = _browser_cpu_s()
                page.goto(url)  # the page follows the mission as it starts
            for line in proc.stdout:  # type: ignore[union-attr]
                out += line
                if "(Ctrl-C to stop)" in line:
                    break
            # the run has ended (not counted: the page's reload of the log after it)
            own, log_cpu = _process_cpu_s(proc.pid)
            row.update(cpu_s=own + log_cpu, mission_cpu_s=own, log_cpu_s=log_cpu)
            if kind == "page":
                row["browser_cpu_s"] = _browser_cpu_s() - browser0
                row["heads"] = int(page.evaluate("window.__heads || 0"))
            with urllib.request.urlopen(url + "api/stats", timeout=30) as r:
                row.update(json.load(r))
            out += stop(proc)
            if kind == "page":
                page.goto(blank_url)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    outcome = _outcome(out)
    row.update(wall_s=outcome["wall_time_s"], first_frame_s=outcome["first_frame_s"] or 0.0)
    return row


COUNT_HEADS = """(() => {  // counts the live heads the page receives (each one it then draws)
  const Orig = window.WebSocket;
  window.__heads = 0;
  window.WebSocket = function (...a) {
    const ws = new Orig(...a);
    ws.addEventListener("message", (e) => { if (e.data.startsWith('{"type":"head"')) window.__heads++; });
    return ws;
  };
  window.WebSocket.prototype = Orig.prototype;
  Object.assign(window.WebSocket, { OPEN: Orig.OPEN, CLOSED: Orig.CLOSED, CONNECTING: Orig.CONNECTING, CLOSING: Orig.CLOSING });
})();"""

KINDS = ("plain", "page", "feed")


def live_figures(runs: dict[str, list[dict]]) -> dict:
    """The live figures from the rounds of each kind: each an overhead
    against the plain runs, of the medians, with its spread over the
    rounds' own pairs (``_stats.spread``)."""
    out: dict = {"live_rounds": len(runs["plain"])}

    def overhead(kind: str, name: str, value) -> None:
        view = [value(r) for r in runs[kind]]
        plain = [value(r) for r in runs["plain"]]
        out[name] = round(statistics.median(view) / statistics.median(plain) - 1.0, 4)
        out[name + "_spread"] = spread([v / p - 1.0 for v, p in zip(view, plain)], higher_is_better=False, digits=3)

    overhead("page", "live_overhead_fraction", lambda r: r["wall_s"])
    overhead("feed", "live_overhead_fraction_no_page", lambda r: r["wall_s"])
    overhead("page", "live_overhead_fraction_less_first_frame", lambda r: r["wall_s"] - r["first_frame_s"])
    overhead("page", "live_overhead_cpu_fraction", lambda r: r["cpu_s"])
    overhead("feed", "live_overhead_cpu_fraction_no_page", lambda r: r["cpu_s"])
    med = lambda kind, key: round(statistics.median(r[key] for r in runs[kind]), 3)  # noqa: E731
    out["live_cpu_s"] = {  # medians, each part until the run's end
        "plain_run": med("plain", "cpu_s"),
        "run": med("page", "cpu_s"),
        "mission_process": med("page", "mission_cpu_s"),
        "log_process": med("page", "log_cpu_s"),
        "server_threads": med("page", "server_cpu_s"),
        "feed_on_tick": med("page", "feed_tick_cpu_s"),
        "browser": med("page", "browser_cpu_s"),
        "no_page_server_threads": med("feed", "server_cpu_s"),
        "no_page_feed_on_tick": med("feed", "feed_tick_cpu_s"),
    }
    out["live_page_heads"] = med("page", "heads")
    out["live_walls_s"] = {k: [round(r["wall_s"], 3) for r in rs] for k, rs in runs.items()}
    out["live_first_frame_s"] = {k: [round(r["first_frame_s"], 2) for r in rs] for k, rs in runs.items()}
    out["live_measured"] = (
        "reparto run missions/deliver_parcel.yaml --seed 0 --json: plain, with --view --speed max and a "
        "page following it, with --view --speed max and no page; rounds interleaved (kinds rotated); "
        "wall: the run's own wall time (ms); overhead: median over median - 1, spread over the rounds' pairs; "
        "CPU: user+system until the run's end of the run's process, its log process, the view server's threads "
        "and the feed's on_tick (both inside the run's process), the browser's processes"
    )
    return out


def main(argv: list[str]) -> None:
    import argparse

    from playwright.sync_api import sync_playwright

    ap = argparse.ArgumentParser(description="reparto view: opening and seeking a one-hour log; the live view's cost.")
    ap.add_argument("--live-only", action="store_true", help="the live figures only")
    ap.add_argument("--rounds", type=int, default=ROUNDS, help=f"live rounds of each kind (default {ROUNDS})")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")
    out: dict = {}
    blank = BlankTab()
    try:
        with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            if not args.live_only:
                log = os.path.join(tmp, "hour.mcap")
                t0 = time.perf_counter()
                one_hour_log(log)
                out["make_1h_log_s"] = round(time.perf_counter() - t0, 1)
                out.update(bench_log(browser, log))
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.add_init_script(COUNT_HEADS)
            runs: dict[str, list[dict]] = {kind: [] for kind in KINDS}
            for i in range(args.rounds):
                for kind in KINDS[i % 3 :] + KINDS[: i % 3]:
                    runs[kind].append(mission_run(page, kind, os.path.join(tmp, f"{kind}{i}.mcap"), blank.url))
            page.close()
            browser.close()
    finally:
        blank.close()
    out.update(live_figures(runs))
    print(json.dumps({"view": out}))


if __name__ == "__main__":
    main(sys.argv[1:])
