"""The post-mortem of a run: one self-contained HTML page, or Markdown.

Everything comes from the log alone (no simulator): the outcome, the
failure chain from the root to the failing leaf, a per-skill Gantt chart
with retries, the localization error over time, the trajectory and routes
over the map, and counts. Plots are matplotlib (Agg) PNGs embedded as
base64 ``data:`` URIs so the page is one file.
"""

from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..ticks import NodeInfo, TickRecord
from ..world import Pose2D
from . import foxglove as fx
from .analysis import Attempt, Counts, attempts, counts, failure_chain, localization_error
from .reader import LogReader

_COLORS = {"SUCCESS": "#2e7d32", "FAILURE": "#c62828", "INVALID": "#9e9e9e", "RUNNING": "#1565c0"}


@dataclass
class PostMortem:
    """What the report shows, computed once from the log."""

    path: str
    outcome: dict[str, str] | None
    run_info: dict[str, str]
    warnings: list[str]
    nodes: list[NodeInfo]
    last_tick: TickRecord | None
    chain: list[tuple[NodeInfo, str, str]]
    attempts: list[Attempt]
    counts: Counts
    loc_t: np.ndarray
    loc_pos_err: np.ndarray
    loc_yaw_err: np.ndarray
    est: list[tuple[float, Pose2D]]
    truth: list[tuple[float, Pose2D]]
    routes: list[np.ndarray]
    grid: tuple[np.ndarray, float, Pose2D] | None
    errors: list[str] = field(default_factory=list)

    @property
    def status(self) -> str:
        if self.outcome:
            return self.outcome.get("status", "UNKNOWN")
        return "INCOMPLETE (log not finalized)"


def analyse(log: LogReader) -> PostMortem:
    ticks = list(log.ticks())
    nodes = log.structure_at()
    last = ticks[-1] if ticks else None
    decisive = last
    for t in reversed(ticks):  # the tick that decided the outcome: the last non-RUNNING root, else the last
        if t.root_status != "RUNNING":
            decisive = t
            break
    att = attempts(ticks)
    est = [(t, fx.pose_from_msg(m)) for t, m in log.decoded("/robot/pose")]
    truth = [(t, fx.pose_from_msg(m)) for t, m in log.decoded("/robot/pose_true")]
    lt, pe, ye = localization_error(est, truth)
    routes = []
    for _t, m in log.decoded("/route"):
        routes.append(np.array([(p.position.x, p.position.y) for p in m.poses]).reshape(-1, 2))
    grid = None
    for _t, g in log.decoded("/map"):
        grid = fx.grid_cells(g)
    errors = [f"[{m.level}] {m.source}: {m.text}" for t in ticks for m in t.messages if m.level == "ERROR"]
    return PostMortem(
        log.path,
        log.outcome,
        log.run_info,
        list(log.warnings),
        nodes,
        last,
        failure_chain(nodes, decisive) if decisive else [],
        att,
        counts(nodes, att, len(ticks)),
        lt,
        pe,
        ye,
        est,
        truth,
        routes,
        grid,
        errors,
    )


# ------------------------------------------------------------------ plots
def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def gantt_png(pm: PostMortem) -> str | None:
    import matplotlib.pyplot as plt

    by_id = {n.id: n for n in pm.nodes}
    leaves = [a for a in pm.attempts if a.node in by_id and not by_id[a.node].children]
    if not leaves:
        return None
    rows = []
    for n in pm.nodes:
        if any(a.node == n.id for a in leaves):
            rows.append(n.id)
    ypos = {nid: i for i, nid in enumerate(rows)}
    dt = 0.05
    fig, ax = plt.subplots(figsize=(10, 0.3 * len(rows) + 1.2))
    for a in leaves:
        ax.barh(
            ypos[a.node],
            max(a.end_s - a.start_s, dt),
            left=a.start_s,
            color=_COLORS[a.result],
            edgecolor="black",
            linewidth=0.3,
        )
    ax.set_yticks(range(len(rows)), [f"{by_id[i].name} ({by_id[i].skill or by_id[i].kind})" for i in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("sim time (s)")
    from matplotlib.patches import Patch

    ax.legend(
        handles=[Patch(color=c, label=s.lower()) for s, c in _COLORS.items()],
        fontsize=7,
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
    )
    ax.grid(axis="x", alpha=0.3)
    return _png(fig)


def localization_png(pm: PostMortem) -> str | None:
    import matplotlib.pyplot as plt

    if len(pm.loc_t) == 0:
        return None
    fig, ax = plt.subplots(figsize=(10, 3))
    ax.plot(pm.loc_t, pm.loc_pos_err, lw=0.8, label="position error (m)")
    ax2 = ax.twinx()
    ax2.plot(pm.loc_t, np.degrees(pm.loc_yaw_err), lw=0.8, color="tab:orange", label="heading error (deg)")
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("m")
    ax2.set_ylabel("deg")
    ax.legend(loc="upper left", fontsize=7)
    ax2.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    return _png(fig)


def trajectory_png(pm: PostMortem) -> str | None:
    import matplotlib.pyplot as plt

    if not pm.truth and not pm.est and pm.grid is None:
        return None
    fig, ax = plt.subplots(figsize=(8, 6.5))
    if pm.grid is not None:
        cells, res, origin = pm.grid
        img = np.where(cells == fx.MAP_OCCUPIED, 0.1, np.where(cells == fx.MAP_UNKNOWN, 0.6, 1.0))
        h, w = cells.shape
        ax.imshow(
            img,
            cmap="gray",
            vmin=0,
            vmax=1,
            origin="lower",
            extent=(origin.x, origin.x + w * res, origin.y, origin.y + h * res),
        )
    for i, r in enumerate(pm.routes):
        ax.plot(r[:, 0], r[:, 1], "--", lw=1, color="tab:green", alpha=0.8, label="routes" if i == 0 else None)
    if pm.truth:
        xy = np.array([(p.x, p.y) for _, p in pm.truth])
        ax.plot(xy[:, 0], xy[:, 1], lw=1.5, color="tab:blue", label="true trajectory")
    if pm.est:
        xy = np.array([(p.x, p.y) for _, p in pm.est])
        ax.plot(xy[:, 0], xy[:, 1], lw=0.8, color="tab:red", alpha=0.7, label="estimated")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7)
    return _png(fig)


# ---------------------------------------------------------------- render
def _skill_rows(pm: PostMortem) -> list[tuple[str, str, int, int, float]]:
    by_id = {n.id: n for n in pm.nodes}
    out = []
    for n in pm.nodes:
        mine = [a for a in pm.attempts if a.node == n.id]
        if n.children or not mine:
            continue
        out.append(
            (
                n.name,
                n.skill or n.kind,
                len(mine),
                sum(a.result == "FAILURE" for a in mine),
                sum(a.end_s - a.start_s for a in mine),
            )
        )
    del by_id
    return out


def _summary_lines(pm: PostMortem) -> list[tuple[str, str]]:
    c = pm.counts
    out = [("outcome", pm.status)]
    if pm.outcome and pm.outcome.get("reason"):
        out.append(("reason", pm.outcome["reason"]))
    for k in ("mission", "scene", "seed", "command"):
        v = pm.run_info.get(k)
        if v and k != "mission":
            out.append((k, v))
    if pm.last_tick is not None:
        out.append(("duration", f"{pm.last_tick.t_s:.2f} s sim"))
    out += [("ticks", str(c.ticks)), ("replans", str(c.replans)), ("retries", str(c.retries))]
    if len(pm.loc_t):
        out.append(
            (
                "localization error",
                f"mean {pm.loc_pos_err.mean():.3f} m, max {pm.loc_pos_err.max():.3f} m, "
                f"final {pm.loc_pos_err[-1]:.3f} m",
            )
        )
    return out


def render_markdown(pm: PostMortem) -> str:
    lines = [f"# Run report: {pm.path}", ""]
    for w in pm.warnings:
        lines.append(f"> {w}")
    lines += [f"- **{k}**: {v}" for k, v in _summary_lines(pm)]
    lines += ["", "## Failure chain" if pm.status != "SUCCESS" else "## Final chain", ""]
    for depth, (n, s, fb) in enumerate(pm.chain):
        lines.append(
            f"{'  ' * depth}- {n.name} [{s}]" + (f" -- {fb}" if fb else "") + (f" ({n.source})" if n.source else "")
        )
    lines += ["", "## Skills", "", "| node | skill | attempts | failures | time (s) |", "|---|---|---|---|---|"]
    for name, skill, k, f, secs in _skill_rows(pm):
        lines.append(f"| {name} | {skill} | {k} | {f} | {secs:.2f} |")
    if pm.errors:
        lines += ["", "## Errors", ""] + [f"- {e}" for e in pm.errors[:50]]
    return "\n".join(lines) + "\n"


def render_html(pm: PostMortem) -> str:
    e = html.escape
    css = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px;font-size:13px}"
        ".SUCCESS{color:#2e7d32}.FAILURE{color:#c62828}.RUNNING{color:#1565c0}.INVALID{color:#777}"
        "pre{background:#f5f5f5;padding:8px}.warn{background:#fff3cd;padding:6px}"
    )
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Reparto run report</title><style>{css}</style>"
        f"</head><body><h1>Run report</h1><p><code>{e(pm.path)}</code></p>"
    ]
    parts += [f"<p class='warn'>{e(w)}</p>" for w in pm.warnings]
    status_cls = pm.status if pm.status in _COLORS else "FAILURE"
    parts.append(
        "<table>"
        + "".join(
            f"<tr><th>{e(k)}</th><td class='{status_cls if k == 'outcome' else ''}'>{e(v)}</td></tr>"
            for k, v in _summary_lines(pm)
        )
        + "</table>"
    )
    parts.append(f"<h2>{'Failure chain' if pm.status != 'SUCCESS' else 'Final chain'}</h2><pre>")
    for depth, (n, s, fb) in enumerate(pm.chain):
        parts.append(
            e("    " * depth)
            + f"{e(n.name)} [<span class='{s}'>{s}</span>]"
            + (e(f" -- {fb}") if fb else "")
            + (e(f"  ({n.source})") if n.source else "")
            + "\n"
        )
    parts.append("</pre>")
    for title, png in (
        ("Skill timeline", gantt_png(pm)),
        ("Localization error", localization_png(pm)),
        ("Trajectory and routes", trajectory_png(pm)),
    ):
        if png:
            parts.append(f"<h2>{title}</h2><img alt='{title}' src='data:image/png;base64,{png}'>")
    parts.append(
        "<h2>Skills</h2><table><tr><th>node</th><th>skill</th><th>attempts</th><th>failures</th><th>time (s)</th></tr>"
    )
    for name, skill, k, f, secs in _skill_rows(pm):
        parts.append(f"<tr><td>{e(name)}</td><td>{e(skill)}</td><td>{k}</td><td>{f}</td><td>{secs:.2f}</td></tr>")
    parts.append("</table>")
    if pm.errors:
        parts.append("<h2>Errors</h2><pre>" + e("\n".join(pm.errors[:200])) + "</pre>")
    mission = pm.run_info.get("mission")
    if mission:
        parts.append(f"<h2>Mission</h2><pre>{e(mission)}</pre>")
    parts.append("</body></html>")
    return "".join(parts)


def report_json(pm: PostMortem) -> dict[str, Any]:
    """``reparto report --json``: the report's figures without the plots."""
    c = pm.counts
    loc = None
    if len(pm.loc_t):
        loc = {
            "mean_m": float(pm.loc_pos_err.mean()),
            "max_m": float(pm.loc_pos_err.max()),
            "final_m": float(pm.loc_pos_err[-1]),
        }
    return {
        "log": str(pm.path),
        "status": pm.status,
        "reason": (pm.outcome or {}).get("reason") or None,
        "run": dict(pm.run_info),
        "warnings": list(pm.warnings),
        "duration_s": pm.last_tick.t_s if pm.last_tick is not None else None,
        "ticks": c.ticks,
        "replans": c.replans,
        "retries": c.retries,
        "chain": [{"name": n.name, "status": s, "feedback": fb, "source": n.source} for n, s, fb in pm.chain],
        "skills": [
            {"node": name, "skill": skill, "attempts": k, "failures": f, "time_s": round(secs, 3)}
            for name, skill, k, f, secs in _skill_rows(pm)
        ],
        "localization_error": loc,
        "errors": list(pm.errors),
    }


def build_report(log: LogReader, fmt: str = "html") -> str:
    import matplotlib

    matplotlib.use("Agg")
    pm = analyse(log)
    return render_html(pm) if fmt == "html" else render_markdown(pm)


__all__ = ["PostMortem", "analyse", "build_report", "render_html", "render_markdown", "report_json", "Any"]
