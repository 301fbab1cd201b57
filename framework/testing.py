"""Tree-level unit tests: run a mission with scripted skills and no robot.

::

    from reparto.framework.testing import run_tree

    def test_pick_is_retried():
        trace = run_tree("missions/deliver_parcel.yaml",
                         mocks={"pick": ["FAILURE", "SUCCESS"]}, default="SUCCESS")
        assert trace.result == "SUCCESS"
        assert trace.outcomes("pick") == ["FAILURE", "SUCCESS"]

A mock keeps the real skill's declared parameters and blackboard ports (so
the mission is still validated against them) and replays a script: each
entry is the status of one tick, shared by every node of that skill, the
last entry repeating. An entry may also be a mapping
``{"status": "SUCCESS", "write": {"route": [...]}}`` that writes blackboard
keys; a FAILURE entry may give ``"reason"``, which must be one of the
real skill's declared failure codes. With the pytest plugin (installed with reparto) the same runner is the
``mission_runner`` fixture.

A single skill against a fake world (a unit test of its state machine)
comes from :func:`make_skill`, built and set up as a mission's node is::

    skill = make_skill(Pick, fake_world, marker_id=7)
    while skill.status != Status.FAILURE: ...
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from py_trees.common import Status

from .builder import skill_node
from .errors import InputError
from .mission import Mission, parse_mission
from .observer import TickObserver
from .registry import Registry, installed
from .runner import Outcome, Runner
from .skill import Port, Skill
from .ticks import NodeInfo, TickRecord
from .validate import check_mission, load_and_check

Script = list


class _ScriptCursor:
    """One script shared by all nodes of a skill: the next tick's status."""

    def __init__(self, script: Script):
        if not script:
            raise ValueError("a mock script needs at least one status")
        self.script, self.index = list(script), 0

    def next(self) -> dict:
        entry = self.script[min(self.index, len(self.script) - 1)]
        self.index += 1
        if isinstance(entry, str):
            entry = {"status": entry}
        return entry


def mock_skill(real: type[Skill], script: Script, starts: list | None = None) -> type[Skill]:
    """A skill class with ``real``'s interface whose ticks follow ``script``;
    each start appends ``(skill, node name, resolved parameters)`` to ``starts``."""
    cursor = _ScriptCursor(script)
    scripted = {e["reason"] for e in script if isinstance(e, dict) and "reason" in e}
    undeclared = sorted(scripted - set(real.failure_codes()))
    if undeclared:
        raise ValueError(
            f"mock of '{real.name}' fails with {', '.join(map(repr, undeclared))}, which the skill does not "
            f"declare (its failures: {', '.join(sorted(real.failures)) or 'none'})"
        )
    writes = dict(real.writes)
    for entry in script:
        if isinstance(entry, dict):
            writes.update({k: Port(doc="mock write") for k in entry.get("write", {}) if k not in writes})

    class Mock(Skill):
        name = real.name  # type: ignore[misc]  # as Skill.name
        params = real.params
        reads = real.reads
        failures = real.failures
        starts: list = []

        def on_start(self) -> None:
            Mock.starts.append((real.name, self.name, dict(vars(self.p))))

        def on_tick(self) -> Status:
            entry = cursor.next()
            for key, value in entry.get("write", {}).items():
                self.bb_set(key, value)
            self.feedback_message = entry.get("feedback", f"mock {entry['status'].lower()}")
            if entry["status"] == "FAILURE" and "reason" in entry:
                return self.fail(entry["reason"])
            return Status[entry["status"]]

    Mock.writes = writes
    Mock.starts = [] if starts is None else starts
    Mock.__name__ = Mock.__qualname__ = f"Mock_{real.__name__}"
    return Mock


def undeclared_failures(cls: type[Skill]) -> list[str]:
    """The literal codes in ``self.fail("code", ...)`` calls of ``cls`` and
    of its skill base classes that ``cls`` does not declare: a skill's
    test asserts this is empty, so a code in a branch no test reaches is
    caught too (``fail`` itself refuses an undeclared code when it runs)."""
    declared, found = set(cls.failure_codes()), set()
    for klass in cls.__mro__:
        if not (isinstance(klass, type) and issubclass(klass, Skill)) or klass is Skill:
            continue
        tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "fail"
                and isinstance(node.func.value, ast.Name)
                and node.func.value.id == "self"
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)
            ):
                found.add(node.args[0].value)
    return sorted(found - declared)


@dataclass
class Trace:
    """What a tree-level run did, tick by tick."""

    outcome: Outcome
    ticks: list[TickRecord]
    nodes: list[NodeInfo]
    mission: Mission | None = field(repr=False, default=None)
    starts: list[tuple[str, str, dict]] = field(repr=False, default_factory=list)
    """``(skill, node name, resolved parameters)`` each time a mocked skill started."""

    @property
    def result(self) -> str:
        return self.outcome.status

    def ids(self, name: str) -> set[int]:
        """Node ids with this display name or skill/node type."""
        found = {n.id for n in self.nodes if name in (n.name, n.kind)}
        if not found:
            raise KeyError(f"no node named {name!r}; nodes: {sorted({n.name for n in self.nodes})}")
        return found

    def statuses(self, name: str) -> list[str]:
        """Status of the named node(s) at every tick they were visited."""
        ids = self.ids(name)
        return [nt.status for t in self.ticks for nt in t.nodes if nt.id in ids]

    def outcomes(self, name: str) -> list[str]:
        """Each finished run of the named node: SUCCESS or FAILURE."""
        return [s for s in self.statuses(name) if s in ("SUCCESS", "FAILURE")]

    def params(self, name: str) -> list[dict]:
        """The parameters a mocked skill (or named node) resolved, ``${...}``
        read from the blackboard, each time it started."""
        return [p for skill, node, p in self.starts if name in (skill, node)]

    def ticked(self, name: str) -> int:
        return len(self.statuses(name))

    def order(self, *names: str) -> list[str]:
        """The names among ``names`` in the order they first finished."""
        ids = {name: self.ids(name) for name in names}
        seen: list[str] = []
        for t in self.ticks:
            for nt in t.nodes:
                if nt.status in ("SUCCESS", "FAILURE"):
                    for name, idset in ids.items():
                        if nt.id in idset and name not in seen:
                            seen.append(name)
        return seen


class _TickList(TickObserver):
    """Keeps every tick's record (tree-level runs are short)."""

    needs_telemetry = False

    def __init__(self):
        self.ticks: list[TickRecord] = []

    def on_tick(self, record, telemetry, blackboard) -> None:
        self.ticks.append(record)


def run_tree(
    mission: str | Path | Mission,
    mocks: dict[str, Script] | None = None,
    *,
    default: str | None = "SUCCESS",
    blackboard: dict[str, Any] | None = None,
    registry: Registry | None = None,
    extra_skills: Iterable[type[Skill]] = (),
    seed: int = 0,
    max_ticks: int = 10_000,
    tick_hz: float = 20.0,
) -> Trace:
    """Run ``mission`` with no world; skills in ``mocks`` follow their
    scripts, the other skills either all return ``default`` at once (a
    status name) or, with ``default=None``, run for real (they then get no
    world)."""
    reg = (registry or installed()).copy()
    for cls in extra_skills:
        reg.register(cls)
    if isinstance(mission, Mission):
        m = mission.with_overrides(blackboard or {})
        errors = check_mission(m, reg, check_scene=False)
        if errors:
            raise InputError(errors)
    elif isinstance(mission, str) and "\n" in mission:
        m = parse_mission(mission, "<test>").with_overrides(blackboard or {})
        errors = check_mission(m, reg, check_scene=False)
        if errors:
            raise InputError(errors)
    else:
        m = load_and_check(mission, reg, blackboard, check_scene=False)
    scripts = dict(mocks or {})
    for name in scripts:
        if name not in reg:
            raise KeyError(f"cannot mock unknown skill {name!r}")
    if default is not None:
        for name in reg.names():
            scripts.setdefault(name, [default])
    starts: list = []
    mocked = {name: mock_skill(reg[name], script, starts) for name, script in scripts.items()}
    ticks = _TickList()
    runner = Runner(
        m,
        reg,
        None,
        seed=seed,
        tick_hz=tick_hz,
        time_limit_s=max_ticks / tick_hz,
        observers=[ticks],
        skill_factory=lambda cls, node, params: mocked.get(cls.name, cls)(node, None, params),
    )
    outcome = runner.run()
    return Trace(outcome, ticks.ticks, runner.tree.nodes if runner.tree else [], m, starts)


def make_skill(
    cls: type[Skill],
    world: Any,
    *,
    node_name: str | None = None,
    mission_seed: int = 0,
    node_id: int = 0,
    services: dict | None = None,
    ports: dict[str, str] | None = None,
    **params: Any,
) -> Skill:
    """One skill, made as the builder makes a mission's node (its random
    generator from ``mission_seed`` and ``node_id``, ``services`` shared when
    given, ``ports`` remapped) and set up (``setup_skill`` ran), ready for
    ``tick_once()``. ``params`` are the mission's parameters; undeclared
    ones and missing required ones are a TypeError here, as the validator
    would reject them; the declared defaults fill in the rest when the node
    starts."""
    unknown = sorted(set(params) - set(cls.params))
    missing = sorted(k for k, prm in cls.params.items() if prm.required and k not in params)
    if unknown or missing:
        raise TypeError(f"{cls.name}: unknown parameters {unknown}, missing required {missing}")
    skill = skill_node(
        cls,
        node_name or cls.name,
        world,
        params,
        ports or {},
        {} if services is None else services,
        mission_seed,
        node_id,
    )
    assert isinstance(skill, Skill)  # no skill_factory: the class itself made it
    skill.setup()
    return skill


@pytest.fixture
def mission_runner():
    """The :func:`run_tree` function, as a pytest fixture."""
    return run_tree
