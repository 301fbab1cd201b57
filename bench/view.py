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
  run without ``--view``: the run's own wall time (``--json``, to the ms).
  Each run goes through bench/_view_run.py (the real command, its renderer's
  first frame taken before the mission's wall clock starts, as
  bench/mission.py does: lavapipe's compilation is the same work with or
  without a view, 4-14 s here and varying by seconds from run to run, while
  the view costs tenths of a second; taking it out of both also makes the
  fraction stricter, its denominator the ~3.5 s of ticking). ``--rounds N``
  (default ``ROUNDS``) rounds, each one run of every kind (plain, page,
  feed) in a rotated order; the figure is the median over the rounds of
  each round's own pair (page / plain - 1: two runs next to each other in
  time, so the machine's drift cancels), ``_pairs`` its quartiles and every
  pair, ``_spread`` as every timed figure's. ``..._no_page``: the feed and
  the server with no page open. ``live_overhead_cpu_fraction``: the same
  pairs by CPU (user + system, from the first tick to the end) of the run's
  process, its log process and the browser; ``..._main_thread_...``: of the
  tick's thread alone; ``..._mission_cpu_...``: of the run's process and its
  log process (what the page makes the mission do, the browser apart).
  ``live_cpu_s``: the medians of those parts by kind
  (the tick's thread, the view server's threads, the native threads, the
  log process, the browser); ``live_cpu_added_s``: the page run's parts less
  its round's plain run's (median); ``live_feed_on_tick_s``: the feed's
  ``on_tick`` on the tick's thread (wall, an upper bound of its CPU);
  ``live_page_heads``: the states the page was sent and drew;
  ``live_page_draw_ms``: the page's answered draw times (to the paint);
  ``live_main_switches``: the tick's thread's context switches by kind
  (voluntary: it blocked, mostly waiting for the GIL or the log's pipe;
  involuntary: preempted), ``..._added`` the page run's less its round's
  plain run's; ``live_main_wait_s``: the tick's thread's run-queue wait by
  kind (schedstat: runnable while another task had its core, i.e. what
  preemption cost it), ``live_main_wait_added_s`` the page run's less its
  round's plain run's (median of the pairs); ``live_main_split_s``: the
  tick's thread's wall from the first tick to the end split into work
  (``cpu``), waiting to run (``wait``) and blocked (the rest: the GIL, the
  log's pipe, a sleep), medians by kind; ``live_overhead_fraction_ci95``: a
  95 % confidence interval of the headline median (seeded percentile
  bootstrap of the pairs, ``_stats.median_ci``); ``live_gc``: the garbage collector's runs and CPU in the run;
  ``live_server``: the view server's wake-ups (each a GIL hand-over from
  the tick's thread), heads, their CPU and bytes, and the HTTP requests. The page is
  opened from a blank loopback page in the same tab (:class:`BlankTab`), as
  a page already open is, when the run prints its URL (before the world is
  built).

``python bench/view.py --live-only`` (the live figures alone) runs 36
missions with the default 12 rounds: about 10 s each on a 2-core machine
(start-up, the renderer's warm-up, ~3.5 s of ticking; ~29 s a round), so
~6 minutes (17 minutes at load 7-28 with the old 9 rounds, the whole script 18).
"""

from __future__ import annotations

import json
import os
import random
import re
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
from _stats import median_ci, spread  # noqa: E402

REPARTO = str(Path(sys.executable).with_name("reparto"))
DRIVER = Path(__file__).resolve().with_name("_view_run.py")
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
ROUNDS = 12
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


def chromium_descendants() -> dict[int, str]:
    """This process's Chromium descendants (the benchmark's own browser;
    other programs' Chromiums are not counted): pid -> its ``/proc`` stat
    line as read now."""
    parent: dict[int, int] = {}
    stats: dict[int, str] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        pid, rest = int(entry), stat[stat.rindex(")") + 2 :].split()
        parent[pid] = int(rest[1])
        if stat[stat.index("(") + 1 : stat.rindex(")")].startswith(("chrom", "headless")):
            stats[pid] = stat
    me, out = os.getpid(), {}
    for pid, stat in stats.items():
        p, seen = pid, 0
        while p in parent and p != me and seen < 64:
            p, seen = parent[p], seen + 1
        if p == me:
            out[pid] = stat
    return out


def _browser_cpu_s() -> float:
    """CPU seconds (user + system, /proc's clock ticks) of this process's
    Chromium descendants (:func:`chromium_descendants`)."""
    total = 0
    for stat in chromium_descendants().values():
        rest = stat[stat.rindex(")") + 2 :].split()
        total += int(rest[11]) + int(rest[12])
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


def _marks(line: str, marks: dict, kind: str) -> bool:
    """A ``bench-cpu`` line of bench/_view_run.py: its CPU parts kept under
    its mark, with the browser's CPU read now (page runs). True if it was one."""
    if not line.startswith("bench-cpu "):
        return False
    parts = json.loads(line[len("bench-cpu ") :])
    parts["browser"] = _browser_cpu_s() if kind == "page" else 0.0
    marks[parts.pop("mark")] = parts
    return True


def mission_run(page, kind: str, log: str, blank_url: str) -> dict:
    """One ``reparto run`` of the delivery, seed 0 (through bench/_view_run.py:
    the renderer warmed before the mission, CPU told in parts): ``kind``
    "plain" (no view), "page" (``--view --speed max`` with the page following
    it) or "feed" (``--view --speed max``, no page open). Its wall time (the
    run's own, to the ms) and, from the mission's first tick to its end, the
    CPU seconds of each part: the main thread, the view server's threads, the
    native threads, the whole process, the browser; the log process's in all
    (it ends with the run); the heads the page drew."""
    cmd = [sys.executable, str(DRIVER), str(MISSION), "--seed", "0", "--log", log, "--no-report", "--quiet", "--json"]
    if kind != "plain":
        cmd += ["--view", "--speed", "max", "--port", "0", "--no-browser"]
        if kind == "page":
            page.goto(blank_url)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    row: dict = {"heads": 0}
    marks: dict[str, dict] = {}
    out = ""
    try:
        for line in proc.stdout:  # type: ignore[union-attr]
            if _marks(line, marks, kind):
                continue
            out += line
            url = re.match(r"viewer: (http://\S+)", line)
            if url and "Ctrl-C" not in line and kind == "page":
                page.goto(url.group(1))  # the page follows the mission from its start
            if "(Ctrl-C to stop)" in line:  # the run has ended; the server serves the written log
                break
        if kind != "plain":
            base = re.search(r"viewer: (http://\S+)", out).group(1)  # type: ignore[union-attr]
            if kind == "page":
                row["heads"] = int(page.evaluate("window.__heads || 0"))
            with urllib.request.urlopen(base + "api/stats", timeout=30) as r:
                row.update(json.load(r))
            out += stop(proc)
            if kind == "page":
                page.goto(blank_url)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    outcome = _outcome(out)
    if set(marks) != {"start", "end"}:
        raise RuntimeError(f"the run told no CPU at its start and end: {out[-500:]}")
    start, end = marks["start"], marks["end"]
    for part in ("main", "server", "native", "process", "browser"):
        row[part + "_cpu_s"] = end[part] - start[part]
    for part in ("voluntary", "involuntary"):
        row["main_switches_" + part] = end["switches"][part] - start["switches"][part]
    row["main_wait_s"] = end["main_wait"] - start["main_wait"]
    row["main_wall_s"] = end["wall"] - start["wall"]
    row["gc_s"], row["gc_runs"] = end["gc"] - start["gc"], end["gc_runs"] - start["gc_runs"]
    row["log_cpu_s"] = end["children"]
    row["cpu_s"] = row["process_cpu_s"] + row["log_cpu_s"] + row["browser_cpu_s"]
    row.update(wall_s=outcome["wall_time_s"], warm_up_s=outcome["first_frame_s"] or 0.0)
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


def paired(view: list[float], plain: list[float], digits: int = 3) -> dict:
    """The rounds' own pairs ``view / plain - 1``: their median (the figure),
    quartiles, range and count. A pair is two runs of one round, next to each
    other in time, so the machine's drift over the rounds cancels in it."""
    pairs = sorted(v / p - 1.0 for v, p in zip(view, plain))
    r = lambda x: float(f"{x:.{digits}g}")  # noqa: E731
    q1, _q2, q3 = statistics.quantiles(pairs, n=4, method="inclusive") if len(pairs) > 1 else pairs * 3
    return {
        "median": r(statistics.median(pairs)),
        "q1": r(q1),
        "q3": r(q3),
        "min": r(pairs[0]),
        "max": r(pairs[-1]),
        "n": len(pairs),
        "pairs": [r(x) for x in pairs],
    }


PARTS = ("main", "server", "native", "log", "browser")


def live_figures(runs: dict[str, list[dict]]) -> dict:
    """The live figures from the rounds of each kind: each the median of the
    rounds' own pairs against the plain run (:func:`paired`), its spread in
    ``_spread`` (``_stats.spread`` of the pairs) and its quartiles in ``_pairs``."""
    out: dict = {"live_rounds": len(runs["plain"])}

    def overhead(kind: str, name: str, value) -> None:
        p = paired([value(r) for r in runs[kind]], [value(r) for r in runs["plain"]])
        out[name] = p["median"]
        out[name + "_spread"] = spread(p["pairs"], higher_is_better=False, digits=3)
        out[name + "_pairs"] = p

    overhead("page", "live_overhead_fraction", lambda r: r["wall_s"])
    # whether the goal holds: a 95 % interval of the pairs' median (seeded bootstrap)
    out["live_overhead_fraction_ci95"] = [
        float(f"{x:.3g}") for x in median_ci(out["live_overhead_fraction_pairs"]["pairs"], level=0.95, seed=0)
    ]
    overhead("feed", "live_overhead_fraction_no_page", lambda r: r["wall_s"])
    overhead("page", "live_overhead_cpu_fraction", lambda r: r["cpu_s"])
    overhead("feed", "live_overhead_cpu_fraction_no_page", lambda r: r["cpu_s"])
    overhead("page", "live_overhead_main_thread_cpu_fraction", lambda r: r["main_cpu_s"])
    overhead("page", "live_overhead_mission_cpu_fraction", lambda r: r["process_cpu_s"] + r["log_cpu_s"])
    med = lambda kind, key: round(statistics.median(r[key] for r in runs[kind]), 4)  # noqa: E731
    out["live_cpu_s"] = {  # medians over the rounds, from the mission's first tick to its end
        kind: {part: med(kind, part + "_cpu_s") for part in PARTS} | {"all": med(kind, "cpu_s")} for kind in KINDS
    }
    out["live_feed_on_tick_s"] = {kind: med(kind, "feed_tick_s") for kind in ("page", "feed")}  # wall, in main
    out["live_cpu_added_s"] = {  # the page run's parts less the same round's plain run's, median of the pairs
        part: round(
            statistics.median(v[part + "_cpu_s"] - p[part + "_cpu_s"] for v, p in zip(runs["page"], runs["plain"])), 4
        )
        for part in PARTS
    }
    out["live_main_switches"] = {  # the tick's thread's context switches (medians): GIL hand-overs, pipe waits
        kind: {part: med(kind, "main_switches_" + part) for part in ("voluntary", "involuntary")} for kind in KINDS
    }
    out["live_main_switches_added"] = {  # the page run's less its round's plain run's, median of the pairs
        part: statistics.median(
            v["main_switches_" + part] - p["main_switches_" + part] for v, p in zip(runs["page"], runs["plain"])
        )
        for part in ("voluntary", "involuntary")
    }
    out["live_main_wait_s"] = {kind: med(kind, "main_wait_s") for kind in KINDS}  # runnable, not running
    out["live_main_wait_added_s"] = round(
        statistics.median(v["main_wait_s"] - p["main_wait_s"] for v, p in zip(runs["page"], runs["plain"])), 4
    )
    out["live_main_split_s"] = {  # the tick's thread's wall between the marks: work, waiting to run, blocked
        kind: {
            "cpu": med(kind, "main_cpu_s"),
            "wait": med(kind, "main_wait_s"),
            "blocked": round(statistics.median(r["main_wall_s"] - r["main_cpu_s"] - r["main_wait_s"] for r in rs), 4),
        }
        for kind, rs in runs.items()
    }
    out["live_gc"] = {kind: {"s": med(kind, "gc_s"), "runs": med(kind, "gc_runs")} for kind in KINDS}
    out["live_server"] = {  # what the view server did (its /api/stats), medians
        kind: {key: med(kind, key) for key in ("wakeups", "heads_sent", "head_cpu_s", "bytes_sent", "requests")}
        for kind in ("page", "feed")
    }
    out["live_page_heads"] = med("page", "heads")
    draws = [ms for r in runs["page"] for ms in r.get("page_ms", [])]  # what the pacing spaced the heads by
    out["live_page_draw_ms"] = {"median": statistics.median(draws), "max": max(draws)} if draws else None
    out["live_walls_s"] = {k: [round(r["wall_s"], 3) for r in rs] for k, rs in runs.items()}
    out["live_warm_up_s"] = {k: [round(r["warm_up_s"], 2) for r in rs] for k, rs in runs.items()}
    out["live_measured"] = (
        "reparto run missions/deliver_parcel.yaml --seed 0 --json (bench/_view_run.py: the real command, the "
        "renderer's first frame taken before the mission's wall clock starts, as bench/mission.py does): plain, "
        "with --view --speed max and a page following it, with --view --speed max and no page; rounds "
        "interleaved (kinds rotated); wall: the run's own wall time (ms); each figure the median over the rounds "
        "of the pair (view run / the same round's plain run - 1), quartiles and every pair in _pairs; CPU: "
        "user+system from the mission's first tick to its end (ns, /proc schedstat) of the run's main thread, "
        "the view server's threads, the native threads, the browser's processes, and the log process's in all; "
        "_cpu_fraction: all of these together; the main thread's run-queue wait: schedstat's second field; "
        "_ci95: seeded percentile bootstrap of the pairs' median"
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
