"""``report.html`` of a batch: one self-contained page.

Success per variant with its Wilson interval (a bar with an error bar),
failure causes, a histogram of mission time, and every failing run with its
log and the commands that reproduce, replay and explain it. Plots are
matplotlib (Agg) PNGs embedded as ``data:`` URIs, as in the run report.
"""

from __future__ import annotations

import html
import os
import shlex
from typing import Any

from ..log.report import _png
from .results import percent


def _variants_png(summary: dict[str, Any]) -> str | None:
    variants = summary["variants"]
    if not variants:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(variants)
    rates = [variants[v]["success_rate"] or 0.0 for v in names]
    lo = [r - variants[v]["wilson95"][0] for v, r in zip(names, rates)]
    hi = [variants[v]["wilson95"][1] - r for v, r in zip(names, rates)]
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(names) + 1.2))
    ax.barh(range(len(names)), rates, xerr=[lo, hi], color="#2e7d32", ecolor="#333", capsize=3)
    ax.set_yticks(range(len(names)), [n[:70] for n in names], fontsize=8)
    ax.set_xlim(0, 1)
    ax.set_xlabel("success rate (Wilson 95 % interval)")
    ax.invert_yaxis()
    fig.tight_layout()
    return _png(fig)


def _histogram_png(rows: list[dict[str, Any]]) -> str | None:
    ok = [r["sim_time_s"] for r in rows if r.get("success")]
    bad = [r["sim_time_s"] for r in rows if not r.get("success") and r.get("sim_time_s")]
    if not ok and not bad:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3))
    ax.hist([ok, bad], bins=30, stacked=True, color=["#2e7d32", "#c62828"], label=["success", "failure"])
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("runs")
    ax.legend()
    fig.tight_layout()
    return _png(fig)


def _img(uri: str | None, alt: str) -> str:
    return f'<img alt="{alt}" src="data:image/png;base64,{uri}">' if uri else ""


def batch_report(summary: dict[str, Any], rows: list[dict[str, Any]], out_dir: str | None = None) -> str:
    """The page, as HTML text; log links are relative to the batch directory."""
    e = html.escape
    o = summary["overall"]
    head = (
        f"<h1>Batch {e(summary['batch'])}</h1><p><b>{o['successes']}/{o['runs']}</b> succeeded: "
        f"{percent(o['success_rate'])} (Wilson 95 %: {percent(o['wilson95'][0])} - {percent(o['wilson95'][1])})"
        + (
            f"; <b>interrupted</b> after {o['runs']} of {summary['planned_runs']} runs"
            if summary["interrupted"]
            else ""
        )
        + "</p>"
    )
    var_rows = "".join(
        f"<tr><td>{e(v)}</td><td>{r['runs']}</td><td>{percent(r['success_rate'])}</td>"
        f"<td>{percent(r['wilson95'][0])} - {percent(r['wilson95'][1])}</td></tr>"
        for v, r in summary["variants"].items()
    )
    causes = (
        "".join(
            f"<tr><td>{e(c['node'])}</td><td>{e(c['reason'])}</td><td>{c['count']}</td>"
            f"<td>{e(', '.join(c['examples']))}</td></tr>"
            for c in summary["failure_causes"]
        )
        or "<tr><td colspan=4>none</td></tr>"
    )
    failing = []
    for r in rows:
        if r.get("success"):
            continue
        log = r.get("log") or ""
        rel = os.path.relpath(log, out_dir) if log and out_dir else log
        cmds = [r.get("command", "")]
        if log:
            cmds += [f"reparto replay {shlex.quote(log)}", f"reparto report {shlex.quote(log)} -o report.html"]
        link = f'<a href="{e(rel)}">{e(os.path.basename(log))}</a>' if log else "(no log kept)"
        tail = (
            f"<details><summary>stderr</summary><pre>{e(r['stderr_tail'])}</pre></details>"
            if r.get("stderr_tail")
            else ""
        )
        failing.append(
            f"<tr><td>{e(r['run_id'])}</td><td>{e(r.get('status', ''))}</td>"
            f"<td>{e(': '.join(x for x in (str(r.get('leaf') or ''), str(r.get('reason', ''))[:200]) if x))}</td><td>{link}</td>"
            f"<td><pre>{e(chr(10).join(cmds))}</pre>{tail}</td></tr>"
        )
    failing_html = "".join(failing) or "<tr><td colspan=5>none</td></tr>"
    return f"""<!doctype html><html><head><meta charset="utf-8"><title>Batch {e(summary["batch"])}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1100px}}table{{border-collapse:collapse;margin:1em 0}}
td,th{{border:1px solid #ccc;padding:4px 8px;text-align:left;vertical-align:top}}pre{{margin:0;font-size:12px}}
img{{max-width:100%}}</style></head><body>
{head}
<h2>Success per variant</h2>{_img(_variants_png(summary), "success per variant")}
<table><tr><th>variant</th><th>runs</th><th>success</th><th>Wilson 95 %</th></tr>{var_rows}</table>
<h2>Failure causes</h2><table><tr><th>node</th><th>reason</th><th>runs</th><th>examples</th></tr>{causes}</table>
<h2>Mission time</h2>{_img(_histogram_png(rows), "mission time histogram")}
<h2>Failing runs</h2><table><tr><th>run</th><th>status</th><th>cause</th><th>log</th><th>reproduce / view</th></tr>
{failing_html}</table></body></html>
"""
