"""What a post-mortem asks of a log: attempts, the failure chain, counts,
localization error. Pure functions over ticks and decoded messages."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .. import kinds
from ..ticks import NodeInfo, TickRecord
from ..world import Pose2D, wrap_angle

TERMINAL = ("SUCCESS", "FAILURE", "INVALID")


@dataclass(frozen=True)
class Attempt:
    """One run of a node: from the tick it started to the tick it finished.

    ``result`` is SUCCESS, FAILURE, INVALID (halted by an ancestor) or
    RUNNING (still running when the log ends)."""

    node: int
    start_s: float
    end_s: float
    start_tick: int
    end_tick: int
    result: str


def attempts(ticks: Iterable[TickRecord]) -> list[Attempt]:
    """Every attempt of every node, in the order they started.

    A node starts an attempt when visited while not RUNNING; the attempt
    ends at its first visit with a terminal status (possibly the same tick),
    or when a tick no longer visits it while it runs (halted: INVALID).
    """
    tracker = AttemptTracker()
    for t in ticks:
        tracker.add(t)
    return tracker.attempts()


class AttemptTracker:
    """:func:`attempts`, one tick at a time (a live view feeds it as the
    mission runs): ``add`` each tick, ``attempts()`` at any point gives the
    finished attempts and the open ones as RUNNING."""

    def __init__(self):
        self.open: dict[int, tuple[float, int]] = {}
        self.done: list[Attempt] = []
        self.last: TickRecord | None = None

    def add(self, t: TickRecord) -> list[Attempt]:
        """Take one tick; returns the attempts it finished."""
        open_, finished = self.open, []
        seen = set()
        for v in t.nodes:
            seen.add(v.id)
            if v.id not in open_:
                open_[v.id] = (t.t_s, t.tick)
            if v.status in TERMINAL:
                s, st = open_.pop(v.id)
                finished.append(Attempt(v.id, s, t.t_s, st, t.tick, v.status))
        for nid in [n for n in open_ if n not in seen]:
            s, st = open_.pop(nid)
            finished.append(Attempt(nid, s, t.t_s, st, t.tick, "INVALID"))
        self.done += finished
        self.last = t
        return finished

    def attempts(self) -> list[Attempt]:
        out = list(self.done)
        if self.last is not None:
            out += [Attempt(nid, s, self.last.t_s, st, self.last.tick, "RUNNING") for nid, (s, st) in self.open.items()]
        out.sort(key=lambda a: (a.start_tick, a.node))
        return out


def failure_chain(nodes: Sequence[NodeInfo], tick: TickRecord) -> list[tuple[NodeInfo, str, str]]:
    """From the root down to the deepest visited node with the root's status
    (FAILURE: the failing leaf; RUNNING: what was running), as (node, status, feedback)."""
    by_id = {n.id: n for n in nodes}
    visited = {v.id: v for v in tick.nodes}
    roots = [n for n in nodes if n.parent is None]
    if not roots:
        return []
    want = tick.root_status
    chain = []
    node: NodeInfo | None = roots[0]
    while node is not None:
        v = visited.get(node.id)
        if v is None:
            break
        chain.append((node, v.status, v.feedback))
        nxt = None
        for c in node.children:
            cv = visited.get(c)
            if cv is not None and cv.status == want:
                nxt = by_id[c]  # the last such child is the one that decided
        node = nxt
    return chain


@dataclass(frozen=True)
class Counts:
    ticks: int
    replans: int
    retries: int
    attempts_by_skill: dict[str, int]
    failures_by_skill: dict[str, int]


def counts(nodes: Sequence[NodeInfo], att: Sequence[Attempt], n_ticks: int) -> Counts:
    """Ticks; replans (a planner's runs beyond its first, per planner node
    that ran: a planner is a node that writes a ``route`` port,
    :func:`~reparto.framework.kinds.writers_of`); retries (child restarts
    under retry decorators)."""
    by_id = {n.id: n for n in nodes}
    per_node: dict[int, int] = {}
    by_skill: dict[str, int] = {}
    fails: dict[str, int] = {}
    for a in att:
        per_node[a.node] = per_node.get(a.node, 0) + 1
        n = by_id.get(a.node)
        if n is not None and n.skill:
            by_skill[n.skill] = by_skill.get(n.skill, 0) + 1
            if a.result == "FAILURE":
                fails[n.skill] = fails.get(n.skill, 0) + 1
    planners = [n.id for n in kinds.writers_of(nodes, kinds.ROUTE) if per_node.get(n.id)]
    replans = sum(per_node[i] for i in planners) - len(planners)
    retries = 0
    for n in nodes:
        if n.kind == "retry" and n.children and per_node.get(n.id):
            retries += max(0, per_node.get(n.children[0], 0) - per_node[n.id])
    return Counts(n_ticks, replans, retries, by_skill, fails)


def localization_error(est: Sequence[tuple[float, Pose2D]], truth: Sequence[tuple[float, Pose2D]]):
    """At each estimate time, the distance (m) and heading error (rad) to the
    latest true pose at or before it. Returns (t_s, pos_err_m, yaw_err_rad) arrays."""
    if not est or not truth:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    tt = np.array([t for t, _ in truth])
    out_t, pe, ye = [], [], []
    for t, p in est:
        i = int(np.searchsorted(tt, t + 1e-9, side="right")) - 1
        if i < 0:
            continue
        q = truth[i][1]
        out_t.append(t)
        pe.append(math.hypot(p.x - q.x, p.y - q.y))
        ye.append(abs(wrap_angle(p.yaw - q.yaw)))
    return np.array(out_t), np.array(pe), np.array(ye)
