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
  --view --speed max`` with a page following it, against the same run
  without ``--view``, mission wall time; ``PAIRS`` alternating rounds, the
  fastest of each kind (noise on a shared machine only adds time).
  ``live_overhead_fraction_no_page``: the same with no page open (the
  feed and the server alone; the difference is the browser's drawing,
  which shares the machine's cores with the mission).
  ``live_overhead_cpu_fraction``: the same pairs by CPU time, less noisy
  on a shared machine: the ``reparto run`` process and its log process
  (user + system, until the run's end: ``/proc`` when ``--view`` prints
  that the page stays up, ``getrusage(RUSAGE_CHILDREN)`` without a view),
  with a view and a page against without, least of each kind;
  ``live_page_cpu_s``: the CPU
  the browser (every Chromium process of this benchmark) spent during the
  runs with a page, the least, and ``live_page_heads``: how many states the
  page drew in that run.
"""

from __future__ import annotations

import json
import os
import random
import re
import resource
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


def _process_cpu_s(pid: int) -> float:
    """CPU seconds of a running process and of its children it has waited for (the log process)."""
    with open(f"/proc/{pid}/stat") as f:
        stat = f.read()
    rest = stat[stat.rindex(")") + 2 :].split()
    return sum(int(v) for v in rest[11:15]) / os.sysconf("SC_CLK_TCK")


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


def mission_run(browser, view: bool, log: str, page_open: bool = True) -> dict:
    """One run: its wall time (as it reports it), its CPU time, the browser's CPU time and heads drawn."""
    cpu0, page0 = _children_cpu_s(), _browser_cpu_s()
    cmd = [REPARTO, "run", str(MISSION), "--seed", "0", "--log", log, "--no-report", "--quiet"]
    if view:
        cmd += ["--view", "--speed", "max", "--port", "0", "--no-browser"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    page = None
    out = ""
    heads = 0
    try:
        if view:
            url = wait_for_url(proc)
            if page_open:
                page = browser.new_page(viewport={"width": 1400, "height": 900})
                page.add_init_script(COUNT_HEADS)
                page.goto(url)  # the page follows the mission as it starts
            for line in proc.stdout:  # type: ignore[union-attr]
                out += line
                if "(Ctrl-C to stop)" in line:
                    break
            cpu = _process_cpu_s(proc.pid)  # the run has ended; not the page's reload of the log after it
            if page is not None:
                heads = int(page.evaluate("window.__heads || 0"))
            page_cpu = _browser_cpu_s() - page0  # until the run ended (the page then reloads the log)
            out += stop(proc)
        else:
            out, _ = proc.communicate(timeout=600)
            page_cpu, cpu = 0.0, _children_cpu_s() - cpu0
    finally:
        if page is not None:
            page.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    m = re.search(r"wall time ([0-9.]+) s", out)
    if not m or "SUCCESS" not in out:
        raise RuntimeError(f"mission did not succeed: {out[-500:]}")
    return {"wall_s": float(m.group(1)), "cpu_s": cpu, "page_cpu_s": page_cpu, "heads": heads}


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
        runs: dict[str, list[dict]] = {"plain": [], "view": [], "view_no_page": []}
        for i in range(PAIRS):
            kinds = ["plain", "view", "view_no_page"]
            for kind in kinds if i % 2 == 0 else kinds[::-1]:
                runs[kind].append(
                    mission_run(
                        browser, kind != "plain", os.path.join(tmp, f"{kind}{i}.mcap"), page_open=kind == "view"
                    )
                )
        browser.close()

    def least(kind: str, key: str) -> float:
        return min(r[key] for r in runs[kind])

    plain, view, no_page = least("plain", "wall_s"), least("view", "wall_s"), least("view_no_page", "wall_s")
    plain_cpu, view_cpu = least("plain", "cpu_s"), least("view", "cpu_s")
    out.update(
        live_overhead_fraction=round((view - plain) / plain, 4),
        live_overhead_fraction_no_page=round((no_page - plain) / plain, 4),
        live_overhead_cpu_fraction=round((view_cpu - plain_cpu) / plain_cpu, 4),
        live_page_cpu_s=round(least("view", "page_cpu_s"), 2),
        live_page_heads=min(r["heads"] for r in runs["view"]),
        live_wall_s=[r["wall_s"] for r in runs["view"]],
        live_no_page_wall_s=[r["wall_s"] for r in runs["view_no_page"]],
        plain_wall_s=[r["wall_s"] for r in runs["plain"]],
        live_cpu_s=[round(r["cpu_s"], 2) for r in runs["view"]],
        plain_cpu_s=[round(r["cpu_s"], 2) for r in runs["plain"]],
    )
    print(json.dumps({"view": out}))


if __name__ == "__main__":
    main(sys.argv[1:])
