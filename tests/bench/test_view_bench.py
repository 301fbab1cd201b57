"""bench/view.py's live figures: each the median of the rounds' own pairs
(not a ratio of medians), with quartiles; every part of the CPU split kept
apart by kind."""

from __future__ import annotations

import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))
import view  # noqa: E402


def test_a_figure_is_the_median_of_the_rounds_pairs_with_quartiles():
    # round 2's machine was twice as slow for both runs: its pair is 0.1, as the others'
    p = view.paired([1.1, 2.2, 1.0, 1.3], [1.0, 2.0, 1.0, 1.0])
    assert p["median"] == 0.1 and p["n"] == 4
    assert p["pairs"] == [0.0, 0.1, 0.1, 0.3]
    assert (p["min"], p["q1"], p["q3"], p["max"]) == (0.0, 0.075, 0.15, 0.3)
    # the ratio of the medians would say 0.1/1.5 = 0.05 here, the pairs 0.1
    assert view.paired([1.1], [1.0])["q1"] == view.paired([1.1], [1.0])["q3"] == 0.1


def _run(
    wall: float, main: float, browser: float = 0.0, server: float = 0.0, switches: int = 20, wait: float = 0.1
) -> dict:
    row = {
        "wall_s": wall,
        "warm_up_s": 4.0,
        "main_cpu_s": main,
        "server_cpu_s": server,
        "native_cpu_s": 0.3,
        "log_cpu_s": 0.8,
        "browser_cpu_s": browser,
        "cpu_s": main + server + 0.3 + 0.8 + browser,
        "heads": 5 if browser else 0,
        "feed_tick_s": 0.05,
        "process_cpu_s": main + server + 0.3,
        "main_switches_voluntary": switches,
        "main_switches_involuntary": 100,
        "main_wait_s": wait,
        "main_wall_s": wall - 0.01,
        "gc_s": 0.002,
        "gc_runs": 5,
    }
    if server:  # a run with --view: its server's /api/stats
        row.update(wakeups=4 if browser else 1, heads_sent=row["heads"], head_cpu_s=0.01, bytes_sent=9000, requests=12)
    return row


def test_live_figures_pair_each_view_run_with_its_rounds_plain_run():
    runs = {
        "plain": [_run(3.5, 3.2), _run(7.0, 3.3)],
        "page": [
            _run(3.6, 3.25, browser=0.3, server=0.05, switches=30, wait=0.15),
            _run(7.3, 3.35, browser=0.4, server=0.05, switches=40, wait=0.2),
        ],
        "feed": [_run(3.5, 3.2, server=0.01), _run(7.0, 3.3, server=0.01)],
    }
    out = view.live_figures(runs)
    assert out["live_rounds"] == 2
    assert out["live_overhead_fraction_pairs"]["pairs"] == [0.0286, 0.0429]
    assert out["live_overhead_fraction"] == 0.0357  # the pairs' median, not 10.9/10.5 - 1
    assert out["live_overhead_fraction_no_page"] == 0.0
    assert out["live_cpu_added_s"]["browser"] == 0.35 and out["live_cpu_added_s"]["server"] == 0.05
    assert out["live_cpu_s"]["page"]["server"] == 0.05 and out["live_cpu_s"]["plain"]["browser"] == 0.0
    assert out["live_page_heads"] == 5
    # the tick's thread's context switches added by the page, by the rounds' pairs (10 and 20)
    assert out["live_main_switches_added"] == {"voluntary": 15, "involuntary": 0}
    assert out["live_server"]["page"]["wakeups"] == 4 and out["live_server"]["feed"]["heads_sent"] == 0
    # the run and its log process, the browser apart: 4.4/4.3 - 1 and 4.5/4.4 - 1, their median
    assert out["live_overhead_mission_cpu_fraction"] == 0.023
    # preemption: the tick's thread waited 0.05 and 0.1 s longer to run with the page
    assert out["live_main_wait_s"] == {"plain": 0.1, "page": 0.175, "feed": 0.1}
    assert out["live_main_wait_added_s"] == 0.075
    # its wall split: 3.59 - 3.25 - 0.15 = 0.19 and 7.29 - 3.35 - 0.2 = 3.74 blocked, their median
    assert out["live_main_split_s"]["page"] == {"cpu": 3.3, "wait": 0.175, "blocked": 1.965}
    # the headline's interval holds its median and lies within the pairs
    lo, hi = out["live_overhead_fraction_ci95"]
    assert 0.0286 <= lo <= out["live_overhead_fraction"] <= hi <= 0.0429
