"""A batch's results: the run table, the summary and its report.

``DIR/runs.jsonl`` (one JSON row per run, appended as runs finish) is the
record; from it this module writes ``runs.parquet`` (pyarrow) and
``runs.csv``, ``summary.json`` / ``summary.md`` (success with a Wilson 95 %
interval overall and per variant, failure causes grouped by (node, reason)
with counts and example runs, mission-time quantiles) and ``report.html``.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

Z_95 = 1.959963984540054
"""Two-sided 95 % normal quantile."""

COLUMNS = [
    "run_id",
    "mission",
    "scene",
    "seed",
    "overrides",
    "world",
    "variant",
    "status",
    "reason",
    "success",
    "failed",
    "leaf",
    "leaf_kind",
    "leaf_reason",
    "sim_time_s",
    "wall_s",
    "tick_wall_s",
    "ticks",
    "delivered",
    "arrived",
    "final_error_m",
    "min_clearance_m",
    "contact",
    "log",
    "command",
    "node",
    "node_id",
    "pid",
    "key",
    "mission_path",
    "stderr_tail",
]


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (0, 1 for n = 0):
    unlike the normal approximation it stays inside [0, 1] and is honest
    at 0/n and n/n."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _rate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    ok = sum(1 for r in rows if r.get("success"))
    lo, hi = wilson_interval(ok, len(rows))
    return {
        "runs": len(rows),
        "successes": ok,
        "success_rate": round(ok / len(rows), 4) if rows else None,
        "wilson95": [round(lo, 4), round(hi, 4)],
    }


def cause(row: dict[str, Any]) -> tuple[str, str]:
    """A failed run's cause: (node, reason), e.g. ``("pick", "grasp_missed")``;
    for a run the tree called a success but a grade failed, ``("grade", what)``."""
    if row.get("status") == "SUCCESS":
        return "grade", str(row.get("failed") or "")
    if row.get("status") in ("CRASHED", "HUNG", "ERROR", "TIMEOUT", "INTERRUPTED"):
        return row.get("leaf") or row["status"], (row.get("leaf_reason") or row.get("reason") or "")[:120]
    return row.get("leaf") or "?", (row.get("leaf_reason") or row.get("reason") or "")[:120]


def summarize(
    rows: list[dict[str, Any]], name: str = "", interrupted: bool = False, planned: int | None = None
) -> dict[str, Any]:
    """The summary dict (what ``summary.json`` holds)."""
    variants: dict[str, list] = defaultdict(list)
    for r in rows:
        variants[r.get("variant", "")].append(r)
    causes: dict[tuple[str, str], list[str]] = defaultdict(list)
    for r in rows:
        if not r.get("success"):
            causes[cause(r)].append(r["run_id"])
    times = np.array([r["sim_time_s"] for r in rows if r.get("success")], dtype=float)
    quant = {f"p{q}": round(float(np.percentile(times, q)), 2) for q in (0, 10, 50, 90, 100)} if len(times) else {}
    statuses: dict[str, int] = defaultdict(int)
    for r in rows:
        statuses[r.get("status", "?")] += 1
    return {
        "batch": name,
        "interrupted": interrupted,
        "planned_runs": planned if planned is not None else len(rows),
        "overall": _rate(rows),
        "statuses": dict(sorted(statuses.items())),
        "variants": {v: _rate(rs) for v, rs in sorted(variants.items())},
        "failure_causes": [
            {"node": node, "reason": reason, "count": len(ids), "examples": ids[:3]}
            for (node, reason), ids in sorted(causes.items(), key=lambda kv: (-len(kv[1]), kv[0]))
        ],
        "mission_time_s_successes": quant,
    }


def percent(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def summary_markdown(summary: dict[str, Any]) -> str:
    o = summary["overall"]
    lines = [f"# Batch {summary['batch']}", ""]
    if summary["interrupted"]:
        lines += [f"**Interrupted**: {o['runs']} of {summary['planned_runs']} runs done.", ""]
    lo, hi = o["wilson95"]
    lines += [
        f"Success: **{o['successes']}/{o['runs']}** = {percent(o['success_rate'])} "
        f"(Wilson 95 %: {percent(lo)} - {percent(hi)})",
        "",
        "| variant | runs | success | Wilson 95 % |",
        "|---|---|---|---|",
    ]
    for v, r in summary["variants"].items():
        lines.append(
            f"| {v} | {r['runs']} | {percent(r['success_rate'])} | {percent(r['wilson95'][0])} - {percent(r['wilson95'][1])} |"
        )
    lines += ["", "## Failure causes", ""]
    if summary["failure_causes"]:
        lines += ["| node | reason | runs | examples |", "|---|---|---|---|"]
        lines += [
            f"| {c['node']} | {c['reason'].replace('|', '/')} | {c['count']} | {', '.join(c['examples'])} |"
            for c in summary["failure_causes"]
        ]
    else:
        lines.append("none")
    q = summary["mission_time_s_successes"]
    if q:
        lines += ["", "## Mission time of successful runs (s)", "", " ".join(f"{k}: {v}" for k, v in q.items())]
    return "\n".join(lines) + "\n"


def write_table(rows: list[dict[str, Any]], out: Path) -> None:
    """``runs.parquet`` and ``runs.csv``: one row per run, :data:`COLUMNS` first."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = COLUMNS + sorted({k for r in rows for k in r} - set(COLUMNS))
    data = {c: [_cell(r.get(c)) for r in rows] for c in cols}
    pq.write_table(pa.table(data), out / "runs.parquet")
    with open(out / "runs.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if r.get(c) is None else r.get(c) for c in cols])


def _cell(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (dict, list)):
        return json.dumps(v, default=str)
    return v


def write_outputs(result) -> None:
    """Every output file of a (possibly partial) batch into its directory."""
    from .report import batch_report

    out, rows = result.out_dir, result.rows
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(rows, result.spec.name, result.interrupted, len(result.spec.runs()))
    summary["wall_s"] = round(result.wall_s, 2)
    summary["warm_up_s"] = [round(w, 2) for w in result.warm_up_s]
    if rows:
        write_table(rows, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    (out / "summary.md").write_text(summary_markdown(summary), encoding="utf-8")
    (out / "report.html").write_text(batch_report(summary, rows, str(out)), encoding="utf-8")
