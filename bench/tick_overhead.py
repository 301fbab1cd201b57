"""Per-tick cost of Reparto's runner vs. a bare py_trees loop, same tree.

The delivery tree of missions/deliver_parcel.yaml is built twice: once by
Reparto with every skill replaced by a scripted mock (RUNNING for a few ticks
then SUCCESS, with realistic blackboard writes), ticked by the Runner with
logging off; once as the same shape of plain py_trees behaviours that do the
same work, ticked in a bare ``root.tick_once()`` loop. Each side is timed
from making its tree to the root's SUCCESS (Reparto's set-up is part of its
cost; a run lasts as many ticks as a real delivery), in CPU time of this
one-threaded process (``time.process_time``: what a neighbour on a shared
machine does not add to), wall time beside. After two untimed warm-up
rounds, 21 interleaved rounds (the order swapped each round); the medians
are compared, the spread (with the fastest round) beside them; the ratio's
spread is that of the rounds' own ratios. ``setup_ms`` is Reparto's set-up
alone (the mocked tree built and set up), CPU.

Prints ``{"tick": {"overhead_ratio_vs_bare_py_trees": R, "us_per_tick": U, ...}}``
(``python bench/tick_overhead.py``, about 3 s).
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
from reparto.framework import behaviours  # noqa: E402
from reparto.framework.builder import build  # noqa: E402
from reparto.framework.registry import installed  # noqa: E402
from reparto.framework.runner import Runner  # noqa: E402
from reparto.framework.skill import Skill  # noqa: E402
from reparto.framework.validate import load_and_check  # noqa: E402

TICKS_PER_SKILL = 160
"""A mocked run then lasts 1591 ticks, as long as a real delivery (1606 at
20 Hz): the tree's set-up weighs on a tick as it does in a mission."""
ROUNDS = 21
WARMUP_ROUNDS = 2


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


_BARE_OPS = {**{op: fn for op, fn in behaviours._OPS.items() if op != "in"}, "in": lambda a, b: a in b}


def bare_copy(node: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    """A plain py_trees tree of the same shape as Reparto's built tree."""
    if isinstance(node, Skill):
        return BareLeaf(node.name, next(iter(type(node).writes), None))
    if isinstance(node, behaviours.Check):
        op = _BARE_OPS[node.op]
        check = py_trees.common.ComparisonExpression(node.key, node.raw_value, op)
        return py_trees.behaviours.CheckBlackboardVariableValue(node.name, check)
    if isinstance(node, behaviours.SetValue):
        return py_trees.behaviours.SetBlackboardVariable(node.name, node.key, node.raw_value, overwrite=True)
    if isinstance(node, py_trees.behaviours.Failure):
        return py_trees.behaviours.Failure(node.name)
    if isinstance(node, py_trees.behaviours.Success):
        return py_trees.behaviours.Success(node.name)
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


def run_reparto(mission, registry) -> tuple[float, float, int]:
    """One whole run by Reparto's Runner (the blackboard written, the tree
    built and set up, ticked to SUCCESS): CPU and wall seconds, ticks."""
    mocks = {name: counting_skill(registry.get(name)) for name in registry.names()}
    runner = Runner(
        mission, registry, None, skill_factory=lambda cls, n, p: mocks[cls.name](n, None, p), time_limit_s=1e6
    )
    c0, t0 = time.process_time(), time.perf_counter()
    outcome = runner.run()
    cpu_s, wall_s = time.process_time() - c0, time.perf_counter() - t0
    assert outcome.status == "SUCCESS", outcome
    return cpu_s, wall_s, outcome.ticks


def run_bare(mission, registry) -> tuple[float, float, int]:
    """The same run as a bare py_trees tree (made and set up, ticked to
    SUCCESS in a ``tick_once`` loop): CPU and wall seconds, ticks."""
    py_trees.blackboard.Blackboard.clear()
    shape = build(mission, registry, None, lambda: 0.0)
    ticks = 0
    c0, t0 = time.process_time(), time.perf_counter()
    root = bare_copy(shape.root)
    root.setup_with_descendants()
    while True:
        root.tick_once()
        ticks += 1
        if root.status in (Status.SUCCESS, Status.FAILURE):
            break
    cpu_s, wall_s = time.process_time() - c0, time.perf_counter() - t0
    assert root.status == Status.SUCCESS
    return cpu_s, wall_s, ticks


def setup_ms(mission, registry) -> float:
    """CPU milliseconds of Reparto's set-up alone: the mocked tree built and set up."""
    mocks = {name: counting_skill(registry.get(name)) for name in registry.names()}
    py_trees.blackboard.Blackboard.clear()
    c0 = time.process_time()
    tree = build(mission, registry, None, lambda: 0.0, skill_factory=lambda cls, n, p: mocks[cls.name](n, None, p))
    tree.root.setup_with_descendants()
    return (time.process_time() - c0) * 1e3


def main() -> None:
    registry = installed()
    mission = load_and_check(REPO / "missions" / "deliver_parcel.yaml", registry, check_scene=False)
    for _ in range(WARMUP_ROUNDS):  # imports, caches, the allocator: not timed
        run_reparto(mission, registry), run_bare(mission, registry)
    samples: dict[str, list[float]] = {"ours": [], "bare": [], "ours_wall": [], "bare_wall": [], "setup": []}
    ticks = 0
    for i in range(ROUNDS):
        # Interleaved, the order swapped every round: a neighbour's burst hits both sides alike.
        sides = [("ours", run_reparto), ("bare", run_bare)]
        for side, run in sides if i % 2 == 0 else sides[::-1]:
            cpu_s, wall_s, n = run(mission, registry)
            assert ticks in (0, n), (side, n, ticks)
            ticks = n
            samples[side].append(cpu_s / n * 1e6)
            samples[side + "_wall"].append(wall_s / n * 1e6)
        samples["setup"].append(setup_ms(mission, registry))
    # Medians over the rounds (goals are judged on them); the spread beside.
    out: dict = {}
    us_ours = figure(out, "us_per_tick", samples["ours"], higher_is_better=False)
    us_bare = figure(out, "us_per_tick_bare_py_trees", samples["bare"], higher_is_better=False)
    out["overhead_ratio_vs_bare_py_trees"] = round(us_ours / us_bare, 3)
    out["overhead_ratio_vs_bare_py_trees_spread"] = spread(
        [o / b for o, b in zip(samples["ours"], samples["bare"])], higher_is_better=False, digits=3
    )
    wall_ours = figure(out, "us_per_tick_wall", samples["ours_wall"], higher_is_better=False)
    wall_bare = figure(out, "us_per_tick_bare_py_trees_wall", samples["bare_wall"], higher_is_better=False)
    out["overhead_ratio_vs_bare_py_trees_wall"] = round(wall_ours / wall_bare, 3)
    figure(out, "setup_ms", samples["setup"], higher_is_better=False)
    print(json.dumps({"tick": {**out, "ticks_per_run": ticks, "rounds": ROUNDS}}))


if __name__ == "__main__":
    main()
