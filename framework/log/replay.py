"""Replay: the tree as it was at one tick, and every status transition.

Pure functions over what :class:`~.reader.LogReader` returns, so they are
tested without files. Glyphs are py_trees' own (``py_trees.display``
symbols): ``{-}`` sequence, ``{o}`` selector, ``/_/`` parallel, ``-^-``
decorator, ``-->`` leaf; status ``o``/``✓`` success, ``x``/``✕`` failure,
``*`` running, ``-`` invalid. As in ``py_trees.display.ascii_tree`` with a
snapshot visitor, only the nodes visited in that tick carry a status.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import py_trees
from py_trees.common import Status

from ..terminal import printable
from ..ticks import NodeInfo, TickRecord
from ..world import Pose2D

_ANSI = re.compile(r"\x1b\[[0-9;]*m")

_KIND_SYMBOL = {
    "sequence": "sequence_with_memory",
    "selector": "selector_with_memory",
    "fallback": "selector_with_memory",
    "parallel": "parallel",
}
_COMPOSITES = set(_KIND_SYMBOL)


def symbols(unicode: bool | None = None, color: bool = False) -> dict:
    """py_trees' display symbols, without ANSI colours unless ``color``."""
    if unicode is None:
        unicode = py_trees.console.has_unicode()
    base = py_trees.display.unicode_symbols if unicode else py_trees.display.ascii_symbols
    return {k: (v if color or not isinstance(v, str) else _ANSI.sub("", v)) for k, v in base.items()}


def node_symbol(node: NodeInfo, syms: Mapping) -> str:
    if node.kind in _KIND_SYMBOL:
        return syms[_KIND_SYMBOL[node.kind]]
    if node.children:
        return syms["decorator"]
    return syms["behaviour"]


def render_tree(nodes: Sequence[NodeInfo], tick: TickRecord | None, syms: Mapping | None = None) -> str:
    """The tree, one node a line, with the tick's status glyphs and feedback."""
    syms = syms or symbols()
    by_id = {n.id: n for n in nodes}
    visited = {n.id: n for n in tick.nodes} if tick is not None else {}
    lines: list[str] = []

    def visit(nid: int, depth: int) -> None:
        n = by_id[nid]
        line = "    " * depth + f"{node_symbol(n, syms)} {printable(n.name)}"
        v = visited.get(nid)
        if v is not None:
            line += f" [{syms[Status[v.status]]}]"
            if v.feedback:
                line += f" -- {printable(v.feedback)}"
        lines.append(line)
        for c in n.children:
            if c in by_id:
                visit(c, depth + 1)

    for root in (n for n in nodes if n.parent is None):
        visit(root.id, 0)
    return "\n".join(lines)


def format_value(v: Any, width: int = 100) -> str:
    """One blackboard value on one line (poses with units, long values cut)."""
    if isinstance(v, Pose2D):
        return f"Pose2D(x={v.x:.3f} m, y={v.y:.3f} m, yaw={v.yaw:.3f} rad)"
    if isinstance(v, list) and v and all(isinstance(p, Pose2D) for p in v):
        return f"[{len(v)} poses: {format_value(v[0])} .. {format_value(v[-1])}]"
    if isinstance(v, dict) and v.get("__type__") == "ndarray":
        stats = "".join(f", {k}={v[k]:.3g}" for k in ("min", "max", "mean") if isinstance(v.get(k), float))
        return f"ndarray{tuple(v['shape'])} {v['dtype']}{stats}"
    if isinstance(v, dict) and v.get("__type__") == "list":
        return f"list of {v['len']}: {v['head']!r}..."
    text = repr(v)
    return text if len(text) <= width else text[: width - 3] + "..."


def render_blackboard(values: Mapping[str, Any]) -> str:
    if not values:
        return "(empty)"
    keys = {k: printable(k) for k in values}
    w = max(len(k) for k in keys.values())
    return "\n".join(f"{keys[k].ljust(w)} : {printable(format_value(v))}" for k, v in sorted(values.items()))


@dataclass(frozen=True)
class Transition:
    """A node's status changed at this tick (``before`` is its last status)."""

    tick: int
    t_s: float
    node: int
    name: str
    before: str
    after: str
    feedback: str


def transitions(nodes: Sequence[NodeInfo], ticks: Iterable[TickRecord]) -> list[Transition]:
    """Every status change, in order.

    A node's status is the one it had when last visited. A RUNNING node that
    a tick does not visit was halted by an ancestor (py_trees sets it
    INVALID), which is a transition too.
    """
    names = {n.id: n.name for n in nodes}
    status: dict[int, str] = {}
    out: list[Transition] = []
    for t in ticks:
        seen = set()
        for v in t.nodes:
            seen.add(v.id)
            before = status.get(v.id, "INVALID")
            if v.status != before:
                out.append(Transition(t.tick, t.t_s, v.id, names.get(v.id, f"#{v.id}"), before, v.status, v.feedback))
                status[v.id] = v.status
        for nid, s in list(status.items()):
            if s == "RUNNING" and nid not in seen:
                out.append(Transition(t.tick, t.t_s, nid, names.get(nid, f"#{nid}"), "RUNNING", "INVALID", "halted"))
                status[nid] = "INVALID"
    return out


def render_timeline(items: Sequence[Transition], syms: Mapping | None = None) -> str:
    syms = syms or symbols()
    if not items:
        return "(no transitions)"
    names = {t.name: printable(t.name) for t in items}
    w = max(len(n) for n in names.values())
    lines = []
    for t in items:
        fb = f"  -- {printable(t.feedback)}" if t.feedback else ""
        lines.append(
            f"{t.t_s:9.2f} s  tick {t.tick:6d}  {names[t.name].ljust(w)}  "
            f"{syms[Status[t.before]]} -> {syms[Status[t.after]]} {t.after}{fb}"
        )
    return "\n".join(lines)
