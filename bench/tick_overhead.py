"""Per-tick cost of Reparto's runner vs. a bare py_trees loop, same tree.

The delivery tree of missions/deliver_parcel.yaml is built twice: once by
Reparto with every skill replaced by a scripted mock (RUNNING for a few ticks
then SUCCESS, with realistic blackboard writes), ticked by the Runner with
logging off; once as the same shape of plain py_trees behaviours that do the
same work, ticked in a bare ``root.tick_once()`` loop. Both run the whole
mission to SUCCESS, alternating 15 rounds; the medians are compared, the
spread (with the fastest round) beside them; the ratio's spread is that of
the rounds' own ratios.

Prints ``{"tick": {"overhead_ratio_vs_bare_py_trees": R, "us_per_tick": U}}``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import py_trees
from py_trees.common import Status

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

sys.path.insert(0, str(REPO / "bench"))
from _stats import figure, spread  # noqa: E402
from reparto.framework.builder import build  # noqa: E402
from reparto.framework.registry import installed  # noqa: E402
from reparto.framework.runner import Runner  # noqa: E402
from reparto.framework.skill import Skill  # noqa: E402
from reparto.framework.validate import load_and_check  # noqa: E402

TICKS_PER_SKILL = 50
ROUNDS = 15


def counting_skill(real: type[Skill]) -> type[Skill]:
    class Counting(real):  # type: ignore[misc, valid-type]
        def on_start(self):
            self.n = 0

        def on_tick(self):
            self.n += 1
            self.feedback_message = f"tick {self.n}"
            if self.writes:
                self.bb_set(next(iter(self.writes)), self.n)
            return Status.SUCCESS if self.n >= TICKS_PER_SKILL else Status.RUNNING

        def on_stop(self, new_status):
            pass

    return Counting


class BareLeaf(py_trees.behaviour.Behaviour):
    """The same work as the mock skill, as a plain py_trees behaviour."""

    def __init__(self, name: str, key: str | None):
        super().__init__(name)
        self.key = key
        self.bb = self.attach_blackboard_client(name)
        if key:
            self.bb.register_key(key=key, access=py_trees.common.Access.WRITE)

    def initialise(self):
        self.n = 0

    def update(self):
        self.n += 1
        self.feedback_message = f"tick {self.n}"
        if self.key:
            self.bb.set(self.key, self.n, overwrite=True)
        return Status.SUCCESS if self.n >= TICKS_PER_SKILL else Status.RUNNING


def bare_copy(node: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    """A plain py_trees tree of the same shape as Reparto's built tree."""
    if isinstance(node, Skill):
        return BareLeaf(node.name, next(iter(type(node).writes), None))
    children = [bare_copy(c) for c in node.children]
    if isinstance(node, py_trees.composites.Sequence):
        return py_trees.composites.Sequence(node.name, memory=node.memory, children=children)
    if isinstance(node, py_trees.composites.Selector):
        return py_trees.composites.Selector(node.name, memory=node.memory, children=children)
    if isinstance(node, py_trees.decorators.Retry):
        return py_trees.decorators.Retry(node.name, children[0], node.num_failures)
    if isinstance(node, py_trees.decorators.Decorator):
        return py_trees.decorators.PassThrough(node.name, children[0])
    raise TypeError(type(node))


def run_reparto(mission, registry) -> tuple[float, int]:
    mocks = {name: counting_skill(registry.get(name)) for name in registry.names()}
    runner = Runner(
        mission, registry, None, skill_factory=lambda cls, n, p: mocks[cls.name](n, None, p), time_limit_s=1e6
    )
    t0 = time.perf_counter()
    outcome = runner.run()
    assert outcome.status == "SUCCESS", outcome
    return time.perf_counter() - t0, outcome.ticks


def run_bare(mission, registry) -> tuple[float, int]:
    py_trees.blackboard.Blackboard.clear()
    shape = build(mission, registry, None, lambda: 0.0)
    root = bare_copy(shape.root)
    root.setup_with_descendants()
    ticks = 0
    t0 = time.perf_counter()
    while True:
        root.tick_once()
        ticks += 1
        if root.status in (Status.SUCCESS, Status.FAILURE):
            break
    assert root.status == Status.SUCCESS
    return time.perf_counter() - t0, ticks


def main() -> None:
    registry = installed()
    mission = load_and_check(REPO / "missions" / "deliver_parcel.yaml", registry, check_scene=False)
    ours, bare, ticks = [], [], 0
    for _ in range(ROUNDS):
        t, ticks = run_reparto(mission, registry)
        ours.append(t / ticks)
        t, bare_ticks = run_bare(mission, registry)
        assert bare_ticks == ticks, (bare_ticks, ticks)
        bare.append(t / bare_ticks)
    # Medians over interleaved rounds (goals are judged on them); the spread beside.
    out: dict = {}
    us_ours = figure(out, "us_per_tick", [t * 1e6 for t in ours], higher_is_better=False)
    us_bare = figure(out, "us_per_tick_bare_py_trees", [t * 1e6 for t in bare], higher_is_better=False)
    out["overhead_ratio_vs_bare_py_trees"] = round(us_ours / us_bare, 3)
    out["overhead_ratio_vs_bare_py_trees_spread"] = spread(
        [o / b for o, b in zip(ours, bare)], higher_is_better=False, digits=3
    )
    print(json.dumps({"tick": {**out, "ticks_per_run": ticks, "rounds": ROUNDS}}))


if __name__ == "__main__":
    main()
