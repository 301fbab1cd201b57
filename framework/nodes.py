"""The control-node vocabulary of the mission format.

One table, :data:`CONTROL_NODES`, says for every composite, decorator and
framework leaf which fields it takes and how many children it has. The
parser, the validator, the JSON Schema and the docs all read it, so the
format has a single definition.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .skill import Param


@dataclass(frozen=True)
class NodeType:
    """A mission-format node type that is not a skill."""

    kind: str  # composite | decorator | leaf
    doc: str
    fields: dict[str, Param] = field(default_factory=dict)

    @property
    def child_field(self) -> str | None:
        return {"composite": "children", "decorator": "child"}.get(self.kind)


_NAME = {"name": Param(str, default=None, doc="display name of the node")}
_MEMORY_SEQ = Param(
    bool,
    default=True,
    doc="remember the running child across ticks; false = reactive (re-tick earlier children every tick)",
)
_MEMORY_SEL = Param(
    bool,
    default=False,
    doc="remember the running child across ticks; false = reactive (higher-priority children are re-checked every tick)",
)

COMPARISONS = ("==", "!=", "<", "<=", ">", ">=", "in", "exists", "missing")

CONTROL_NODES: dict[str, NodeType] = {
    "sequence": NodeType(
        "composite",
        "Tick children in order; fail on the first failure, succeed when all succeed.",
        {**_NAME, "memory": _MEMORY_SEQ},
    ),
    "selector": NodeType(
        "composite", "Tick children in order until one does not fail (a fallback).", {**_NAME, "memory": _MEMORY_SEL}
    ),
    "parallel": NodeType(
        "composite",
        "Tick all children every tick.",
        {
            **_NAME,
            "policy": Param(
                str,
                default="success_on_all",
                choices=("success_on_all", "success_on_one"),
                doc="when the parallel succeeds",
            ),
            "synchronise": Param(
                bool, default=True, doc="with success_on_all: do not re-tick children that already succeeded"
            ),
        },
    ),
    "retry": NodeType(
        "decorator",
        "Re-run the child after a failure, up to `attempts` tries in all.",
        {**_NAME, "attempts": Param(int, default=3, min=1, max=1000, doc="tries in all, the first included")},
    ),
    "repeat": NodeType(
        "decorator",
        "Run the child `count` times in a row (fails as soon as it fails).",
        {**_NAME, "count": Param(int, default=2, min=-1, max=1_000_000, doc="successes needed; -1 repeats forever")},
    ),
    "timeout": NodeType(
        "decorator",
        "Fail and stop the child if it runs longer than `seconds` of mission time.",
        {**_NAME, "seconds": Param(float, min=0.0, doc="limit", unit="s")},
    ),
    "inverter": NodeType("decorator", "Swap SUCCESS and FAILURE of the child.", dict(_NAME)),
    "force_success": NodeType("decorator", "Report SUCCESS when the child fails.", dict(_NAME)),
    "force_failure": NodeType("decorator", "Report FAILURE when the child succeeds.", dict(_NAME)),
    "check": NodeType(
        "leaf",
        "Compare a blackboard value; SUCCESS if the comparison holds, else FAILURE.",
        {
            **_NAME,
            "key": Param(str, doc="blackboard key"),
            "op": Param(str, default="==", choices=COMPARISONS, doc="comparison ('in': one of a list of values)"),
            "value": Param(
                (str, int, float, bool, list, dict), default=True, doc="value to compare with (a list for 'in')"
            ),
        },
    ),
    "set": NodeType(
        "leaf",
        "Write a value to the blackboard; SUCCESS.",
        {
            **_NAME,
            "key": Param(str, doc="blackboard key"),
            "value": Param((str, int, float, bool, list, dict), doc="value to write"),
        },
    ),
    "wait": NodeType(
        "leaf",
        "RUNNING for `seconds` of mission time, then SUCCESS.",
        {**_NAME, "seconds": Param(float, min=0.0, doc="how long", unit="s")},
    ),
    "succeed": NodeType("leaf", "Always SUCCESS.", dict(_NAME)),
    "fail": NodeType("leaf", "Always FAILURE.", dict(_NAME)),
}

ALIASES = {"fallback": "selector"}

SUBTREE_FIELDS = {"subtree", "with", "name"}
"""A subtree reference is the one node with more than one key:
``{subtree: go_to, with: {goal: table_A}}``."""
