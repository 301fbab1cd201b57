"""Side by side in one browser: two checkouts' viewer pages, Chromium's CPU per live head and at first layout.

Usage::

    python tools/ab_page_cpu.py BASE_CHECKOUT [NEW_CHECKOUT] --log LOG [--rounds N] [--heads K] [--trace]

bench/view.py measures the page inside whole missions, whose wall and CPU
vary by tenths of a second from run to run on a shared machine, for ~3
heads a run; this tool measures the page alone. One ``reparto view LOG``
(this checkout's server) serves both sides; only the page's files differ:
each side's ``framework/view/static/`` is served to the page through
Playwright's request routing. One headless Chromium (bench/view.py's
flags, a 1400x900 viewport), the sides alternating round by round, each
round on each side:

* ``first_layout``: from a loopback blank page (as bench/view.py opens it,
  the renderer process kept) to the page's first tick drawn, its timeline
  drawn and two more frames painted: the CPU seconds of every Chromium
  process of this tool (their threads' ``/proc/PID/task/TID/schedstat``, ns);
* ``head``: ``K`` states of the log spread over the mission, fetched
  beforehand, drawn as a live head is while following a run (the page's
  live mode: ``view.live`` and ``view.follow``, one ``render`` in an
  animation frame, then waited until painted, 120 ms apart): the CPU per
  head, by the same count, and the page's draw time to the paint (ms).

Prints one JSON object: per figure each side's median, their ratio
(base / new: above 1, the new page is cheaper), each round's ratio and
their median, the CPU by Chromium process type (browser, renderer, gpu,
utility). ``--trace``: also the new side's Chromium trace of its heads,
summed by phase (script, style, layout, paint, raster, compositing) on the
thread time (``tdur``), per head.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
from collections import Counter
from pathlib import Path

from _checkout import named_checkout  # tools/, this script's folder

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE / "bench"))
import view as bench_view  # noqa: E402 - bench/view.py: the browser's flags, the blank tab, the URL

STATIC = "framework/view/static"

PHASES = {  # Chromium trace events (thread time) by what they do, for --trace
    "FunctionCall": "script",
    "FireAnimationFrame": "script",
    "UpdateLayoutTree": "style",
    "Layout": "layout",
    "PrePaint": "paint",
    "Paint": "paint",
    "Layerize": "paint",
    "Commit": "commit",
    "RasterTask": "raster",
    "Display::DrawAndSwap": "composite (viz)",
    "ImageDecodeTask": "image decode",
    "v8.compile": "compile",
    "v8.parseOnBackground": "compile",
    "ParseHTML": "parse",
    "EvaluateScript": "script",
    "Decode Image": "image decode",
}

CATEGORIES = ["devtools.timeline", "disabled-by-default-devtools.timeline", "cc", "viz", "v8"]

HEADS_JS = """async (heads) => {
  const frame = () => new Promise((r) => requestAnimationFrame(() => r()));
  const painted = () => new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));
  view.live = true; view.follow = true;  // as when following a live run: the URL is not rewritten
  const out = [];
  for (const state of heads) {
    const t0 = performance.now();
    await frame();
    ++view.request;
    render(state);
    await painted();
    out.push(performance.now() - t0);
    await new Promise((r) => setTimeout(r, 120));
  }
  return out;
}"""


def chromium_cpu_s() -> dict[str, float]:
    """CPU seconds of this process's Chromium descendants by process type
    (``--type=`` of their command line; none: the browser process), by
    their threads' schedstat."""
    out: Counter = Counter()
    for pid in bench_view.chromium_descendants():
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().split(b"\0")
        except OSError:
            continue  # it ended meanwhile
        m = re.search(rb"--type=([a-z-]+)", b" ".join(cmd))  # a renderer rewrites its title: one string
        kind = m.group(1).decode() if m else "browser"
        out[kind.replace("-process", "")] += _threads_cpu_s(pid)
    return dict(out)


def _threads_cpu_s(pid: int) -> float:
    """CPU seconds of a process's live threads (their schedstat, ns: finer
    than /proc's 10 ms clock ticks, which a 10 ms head would round away)."""
    total = 0
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/schedstat") as f:
                total += int(f.read().split()[0])
        except (OSError, ValueError, IndexError):
            continue  # the thread ended meanwhile
    return total / 1e9


def _less(a: dict, b: dict) -> dict:
    return {k: a.get(k, 0.0) - b.get(k, 0.0) for k in set(a) | set(b)}


def side_round(page, url: str, blank: str, static: Path, heads: int, tracer=None) -> dict:
    """One side's round: its first layout and ``heads`` heads (see the module's docstring)."""
    page.unroute("**/static/*")
    page.route(
        "**/static/*", lambda route: route.fulfill(path=static / route.request.url.split("/static/")[1].split("?")[0])
    )
    page.goto(blank)
    page.wait_for_timeout(200)
    if tracer:
        tracer.start_tracing(page=page, categories=CATEGORIES)
    c0 = chromium_cpu_s()
    page.goto(url)
    page.wait_for_selector("body[data-tick]", timeout=60_000)
    page.wait_for_function("document.getElementById('timeline').dataset.bars > 0", timeout=60_000)
    page.evaluate("new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => setTimeout(r, 0))))")
    first = _less(chromium_cpu_s(), c0)
    first_trace = phases(tracer.stop_tracing(), 1) if tracer else None
    first_tick, last_tick = page.evaluate("[view.meta.first_tick, view.meta.last_tick]")
    ticks = [first_tick + (last_tick - first_tick) * (i + 1) // (heads + 1) for i in range(heads)]
    page.evaluate(
        "async (ts) => { window.__heads = []; for (const t of ts) window.__heads.push(await getJSON(`/api/state?tick=${t}`)); }",
        ticks,
    )
    page.wait_for_timeout(300)
    if tracer:
        tracer.start_tracing(page=page, categories=CATEGORIES)
    c1 = chromium_cpu_s()
    ms = page.evaluate(f"async () => ({HEADS_JS})(window.__heads)")
    per_head = {k: v / heads for k, v in _less(chromium_cpu_s(), c1).items()}
    row = {"first_layout": first, "head": per_head, "draw_ms": statistics.median(ms)}
    if tracer:
        row["trace"] = {"first_layout": first_trace, "head": phases(tracer.stop_tracing(), heads)}
    return row


def phases(trace: bytes, heads: int) -> dict[str, float]:
    """Thread milliseconds per head by phase (``PHASES``), of a trace."""
    out: Counter = Counter()
    for e in json.loads(trace)["traceEvents"]:
        phase = PHASES.get(e.get("name", ""))
        if phase and e.get("ph") == "X":
            out[phase] += e.get("tdur", e.get("dur", 0)) / 1000 / heads
    return {k: round(v, 2) for k, v in sorted(out.items())}


def _compare(rows: dict[str, list[dict]], pick) -> dict:
    base, new = [pick(r) for r in rows["base"]], [pick(r) for r in rows["new"]]
    mb, mn = statistics.median(base), statistics.median(new)
    return {
        "base": round(mb, 4),
        "new": round(mn, 4),
        "ratio_base_over_new": round(mb / mn, 3) if mn else None,
        "round_ratios": [round(b / n, 3) if n else None for b, n in zip(base, new)],
        "median_round_ratio": round(statistics.median(b / n for b, n in zip(base, new) if n), 3),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="?", default=str(HERE))
    ap.add_argument("--log", help="a Reparto log (a delivery's, with the world channels)")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--heads", type=int, default=10)
    ap.add_argument("--trace", action="store_true", help="also the new side's heads, by phase (thread ms per head)")
    args = ap.parse_args(argv)
    sides = {k: named_checkout(v, f"{STATIC}/index.html") / STATIC for k, v in (("base", args.base), ("new", args.new))}
    for name, value in (("rounds", args.rounds), ("heads", args.heads)):
        if value < 1:
            print(f"--{name}:1:1: error: at least one {name[:-1]}, not {value}", file=sys.stderr)
            return 2
    if args.log is None or not Path(args.log).is_file():
        print(f"{args.log or '--log'}:1:1: error: no such log (--log LOG: a Reparto log to draw)", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    server = subprocess.Popen(
        [bench_view.REPARTO, "view", args.log, "--port", "0", "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    blank = bench_view.BlankTab()
    rows: dict[str, list[dict]] = {"base": [], "new": []}
    try:
        url = bench_view.wait_for_url(server)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=bench_view.CHROMIUM, args=bench_view.ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            side_round(page, url, blank.url, sides["new"], 2)  # warm: the renderer process, the caches
            for r in range(args.rounds):
                for side in ("base", "new") if r % 2 == 0 else ("new", "base"):
                    tracer = browser if args.trace and side == "new" and r == args.rounds - 1 else None
                    rows[side].append(side_round(page, url, blank.url, sides[side], args.heads, tracer))
            browser.close()
        if errors:
            print(f"{args.log}:1:1: error: the page raised: {errors[0]}", file=sys.stderr)
            return 1
    finally:
        blank.close()
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
    kinds = sorted({k for rs in rows.values() for r in rs for k in r["head"]})
    out = {
        "first_layout_cpu_s": _compare(rows, lambda r: sum(r["first_layout"].values())),
        "head_cpu_s": _compare(rows, lambda r: sum(r["head"].values())),
        "draw_ms": _compare(rows, lambda r: r["draw_ms"]),
        "head_cpu_s_by_process": {
            k: {s: round(statistics.median(r["head"].get(k, 0.0) for r in rows[s]), 4) for s in rows} for k in kinds
        },
        "rounds": args.rounds,
        "heads": args.heads,
        "measured": "Chromium's CPU (its threads' schedstat, ns, every process of this tool's browser), sides alternating",
    }
    if args.trace:
        out["trace_ms_new"] = rows["new"][-1]["trace"]
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
