"""The goals of every benchmark figure, and a Markdown table of a results
file against them (``python bench/_goals.py [bench/results/latest.json]``).

A timed figure's value is its median (``bench/_stats.py``): goals are
judged on the median, and the table shows the spread beside it.
docs/benchmarks.md carries this table (``bench/make_page.py`` makes it from
the committed results file); ``make bench`` prints it after the run.
"""

from __future__ import annotations

import json
import operator
import sys
from pathlib import Path

# key, goal comparison, goal value, what the thesis measured (if anything)
GOALS = [
    ("tick.overhead_ratio_vs_bare_py_trees", "<=", 1.5, ""),
    ("world.physics_steps_per_s", None, None, ""),
    ("world.scan_ms", None, None, ""),
    ("world.frame_ms", None, None, ""),
    ("mcl.update_hz_1000x60", ">=", 1000, "1000 particles: 1776 s for one route"),
    ("mcl.update_hz_10000x60", ">=", 150, ""),
    ("mcl.speedup_vs_plain_raycast", ">=", 100, "per-particle ray casting"),
    ("mcl.speedup_vs_numpy_raycast", None, None, "ray casting, vectorised"),
    ("plan.ms_office", "<=", 5, ""),
    ("plan.speedup_vs_networkx_pixel_graph", ">=", 20, "networkx A*, one node per pixel"),
    ("localization.global_success_rate", ">=", 0.99, "low at 3000 particles; wrong at 1000-2000"),
    ("localization.track_err_mean_m", "<=", 0.03, ""),
    ("localization.track_err_max_m", "<=", 0.10, ""),
    ("navigation.arrival_success_rate", ">=", 1.0, ""),
    ("navigation.first_hop_fraction", "<=", 0.0, ""),
    ("navigation.collision_free_rate", ">=", 1.0, ""),
    ("align.success_rate", ">=", 0.95, ""),
    ("pick.success_rate", ">=", 0.95, ""),
    ("place.error_m", "<=", 0.03, ""),
    ("vision.detect_ms", None, None, ""),
    ("log.overhead_fraction", "<=", 0.10, ""),
    ("log.mb_per_min_no_images", "<=", 5, ""),
    ("log.seek_ms_1h", "<=", 100, ""),
    ("view.open_s_1h", "<=", 2, ""),
    ("view.seek_ms_p95", "<=", 100, ""),
    ("view.live_overhead_fraction", "<=", 0.05, ""),
    ("startup.first_tick_s", "<=", 1.5, ""),
    ("startup.cold_first_tick_s", None, None, ""),
    ("startup.renderer_s", None, None, ""),
    ("startup.first_tick_warmed_renderer_s", None, None, ""),
    ("mission.rtf", ">=", 25, "350 s for one route at 100 particles"),
    ("delivery.success_rate", ">=", 0.95, ""),
    ("delivery.median_mission_s", None, None, ""),
    ("batch.speedup_vs_sequential_cli", ">=", 2.5, ""),
    ("batch.per_run_overhead_s", "<=", 0.3, ""),
]

_OPS = {"<=": operator.le, ">=": operator.ge}


def lookup(results: dict, key: str):
    node = results
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def shown(results: dict, key: str) -> str:
    """The figure as text: ``median (min-max, n=N)`` where it has a spread."""
    value = lookup(results, key)
    if value is None:
        return "not measured"
    text = f"{value:.4g}" if isinstance(value, float) else str(value)
    sp = lookup(results, key + "_spread")
    if isinstance(sp, dict) and {"min", "max", "n"} <= set(sp):
        text += f" ({sp['min']:.4g}-{sp['max']:.4g}, n={sp['n']})"
    return text


def shown_rounds(results: dict, key: str) -> str:
    """The figure's spread as text, led by the spread's own median where it
    has one: ``median (min-max, n=N)``. For a ratio of medians (an overhead,
    a speed-up) that is the median of the rounds' own ratios, which can
    differ from the figure; without a spread, the figure as ``shown``."""
    sp = lookup(results, key + "_spread")
    if not (isinstance(sp, dict) and {"median", "min", "max", "n"} <= set(sp)):
        return shown(results, key)
    return f"{sp['median']:.4g} ({sp['min']:.4g}-{sp['max']:.4g}, n={sp['n']})"


def met(results: dict, key: str, op: str | None, goal) -> str:
    value = lookup(results, key)
    if op is None or not isinstance(value, (int, float)) or isinstance(value, bool):
        return "-"
    return "yes" if _OPS[op](value, goal) else "**no**"


def table(results: dict) -> str:
    rows = ["| figure | measured (median, spread) | goal | met |", "|---|---|---|---|"]
    for key, op, goal, _thesis in GOALS:
        if op is None:
            rows.append(f"| `{key}` | {shown(results, key)} | - | - |")
            continue
        rows.append(f"| `{key}` | {shown(results, key)} | {op} {goal:g} | {met(results, key, op, goal)} |")
    return "\n".join(rows)


if __name__ == "__main__":
    path = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent / "results" / "latest.json")
    print(table(json.loads(path.read_text())))
