"""Mission model -> py_trees tree.

:func:`build` expands subtrees, creates one py_trees behaviour per mission
node (composites and decorators from py_trees, mission-time leaves from
:mod:`.behaviours`, skills from the registry), numbers nodes in pre-order
and describes each as a :class:`~reparto.framework.ticks.NodeInfo` for the
log and for replay.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import py_trees
from py_trees import composites, decorators
from py_trees.common import ParallelPolicy

from . import behaviours
from .errors import InputError
from .kinds import written_kinds
from .mission import Mission, MissionNode, expand
from .nodes import CONTROL_NODES
from .registry import Registry
from .skill import Skill
from .ticks import NodeInfo
from .world import World

SkillFactory = Callable[[type[Skill], str, dict[str, Any]], py_trees.behaviour.Behaviour]
"""``(skill class, node name, params) -> behaviour``: lets tests substitute mocks."""


@dataclass
class BuiltTree:
    """A built tree and what the runner and logger need to know about it."""

    root: py_trees.behaviour.Behaviour
    nodes: list[NodeInfo]
    behaviours: list[py_trees.behaviour.Behaviour]
    """Indexed by node id."""
    ids: dict[Any, int]
    """py_trees behaviour uuid -> node id."""
    services: dict[str, Callable[[], None]] = field(default_factory=dict)

    skills: list[Skill] = field(default_factory=list)

    def __post_init__(self):
        self.skills = [b for b in self.behaviours if isinstance(b, Skill)]


def _composite(node: MissionNode, name: str, children: list) -> py_trees.behaviour.Behaviour:
    f = node.fields
    spec = CONTROL_NODES[node.type].fields
    opt = lambda key: f.get(key, spec[key].default)  # noqa: E731
    if node.type == "sequence":
        return composites.Sequence(name, memory=opt("memory"), children=children)
    if node.type == "selector":
        return composites.Selector(name, memory=opt("memory"), children=children)
    policy = (
        ParallelPolicy.SuccessOnAll(synchronise=opt("synchronise"))
        if opt("policy") == "success_on_all"
        else ParallelPolicy.SuccessOnOne()
    )
    return composites.Parallel(name, policy=policy, children=children)


def _decorator(node: MissionNode, name: str, child, clock) -> py_trees.behaviour.Behaviour:
    f = node.fields
    spec = CONTROL_NODES[node.type].fields
    opt = lambda key: f.get(key, spec[key].default)  # noqa: E731
    match node.type:
        case "retry":
            return decorators.Retry(name, child, num_failures=opt("attempts"))
        case "repeat":
            return decorators.Repeat(name, child, num_success=opt("count"))
        case "timeout":
            return behaviours.Timeout(name, child, float(f["seconds"]), clock)
        case "inverter":
            return decorators.Inverter(name, child)
        case "force_success":
            return decorators.FailureIsSuccess(name, child)
        case "force_failure":
            return decorators.SuccessIsFailure(name, child)
    raise AssertionError(node.type)


def _leaf(node: MissionNode, name: str, clock) -> py_trees.behaviour.Behaviour:
    f = node.fields
    match node.type:
        case "check":
            return behaviours.Check(name, f["key"], f.get("op", "=="), f.get("value", True))
        case "set":
            return behaviours.SetValue(name, f["key"], f["value"])
        case "wait":
            return behaviours.Wait(name, float(f["seconds"]), clock)
        case "succeed":
            return py_trees.behaviours.Success(name)
        case "fail":
            return py_trees.behaviours.Failure(name)
    raise AssertionError(node.type)


def skill_node(
    cls: type[Skill],
    name: str,
    world: World | None,
    params: dict[str, Any],
    ports: dict[str, str],
    services: dict[str, Callable[[], None]],
    seed: int,
    node_id: int,
    skill_factory: SkillFactory | None = None,
) -> py_trees.behaviour.Behaviour:
    """The behaviour of one skill node: made by ``skill_factory`` (default:
    the class itself), its ports bound to the mission's keys, the mission's
    shared services attached, and its random generator seeded from the
    mission seed and the node id (so a node draws the same numbers whatever
    the other nodes do). :func:`reparto.framework.testing.make_skill` makes
    single skills for unit tests through this same function."""
    behaviour = (skill_factory or (lambda c, n, p: c(n, world, p)))(cls, name, params)
    if isinstance(behaviour, Skill):
        if ports:
            behaviour.bind_ports(ports)
        behaviour.services = services
        behaviour.rng = np.random.default_rng([seed, node_id])
    return behaviour


def build(
    mission: Mission,
    registry: Registry,
    world: World | None,
    clock: Callable[[], float],
    seed: int = 0,
    skill_factory: SkillFactory | None = None,
) -> BuiltTree:
    """Build the py_trees tree of a validated mission."""
    root_node, errors = expand(mission)
    if errors or root_node is None:
        raise InputError(errors)
    nodes: list[NodeInfo] = []
    made: list[py_trees.behaviour.Behaviour] = []
    services: dict[str, Callable[[], None]] = {}

    def make(node: MissionNode, parent: int | None) -> int:
        node_id = len(nodes)
        nodes.append(None)  # type: ignore[arg-type]  # reserve the pre-order slot
        made.append(None)  # type: ignore[arg-type]
        name = str(node.name or (node.type if node.type != "subtree" else node.subtree))
        params = {k: v for k, v in node.fields.items() if k not in ("name", "ports")}
        ports = dict(node.fields.get("ports") or {}) if node.type not in CONTROL_NODES else {}
        child_ids = [make(child, node_id) for child in node.children]
        children = [made[i] for i in child_ids]
        spec = CONTROL_NODES.get(node.type)
        skill_name = None
        behaviour: py_trees.behaviour.Behaviour
        kinds: dict[str, str] = {}
        if node.type == "subtree":
            behaviour = behaviours.Subtree(name, children[0])
            params = dict(node.with_args)
        elif spec and spec.kind == "composite":
            behaviour = _composite(node, name, children)
        elif spec and spec.kind == "decorator":
            behaviour = _decorator(node, name, children[0], clock)
        elif spec:
            behaviour = _leaf(node, name, clock)
        else:
            cls = registry[node.type]
            skill_name = node.type
            kinds = written_kinds(cls.writes, ports)
            behaviour = skill_node(cls, name, world, params, ports, services, seed, node_id, skill_factory)
        source = f"{node.path or mission.path}:{node.loc.line}:{node.loc.col}"
        nodes[node_id] = NodeInfo(
            node_id, name, node.type, parent, tuple(child_ids), skill_name, params, source, ports, kinds
        )
        made[node_id] = behaviour
        return node_id

    root = made[make(root_node, None)]
    ids = {b.id: i for i, b in enumerate(made)}
    for i, b in enumerate(made):
        b.reparto_id = i  # type: ignore[attr-defined]  # read on every tick: an int attribute beats hashing the uuid
    return BuiltTree(root, nodes, made, ids, services)
