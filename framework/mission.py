"""The mission format: YAML text -> :class:`Mission` model.

This module checks the *shape* of a mission (top-level keys, one-key node
mappings, ``children`` lists, ``child`` fields, subtree references) and
collects every problem as a located :class:`Diagnostic`. What the shape
*means* (does skill ``pik`` exist, is ``particles: -3`` allowed, is
``${parcel}`` defined, is ``table_Z`` in the scene) is
:mod:`reparto.framework.validate`'s job.

See docs/missions.md for the format.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import Diagnostic, InputError
from .nodes import ALIASES, CONTROL_NODES, SUBTREE_FIELDS
from .resources import is_mission_name, shipped_mission, shipped_missions
from .skill import REF_PATTERN
from .yamlsrc import Loc, YList, YMap, loc_of, number_hint, parse_yaml, read_text

TOP_LEVEL = {
    "mission": "the mission's name (required)",
    "description": "what it does, for people",
    "scene": "scene name (scenes/NAME.yaml) or a path",
    "blackboard": "mission parameters, overridable with --set key=value",
    "tree": "the root node (required)",
    "subtrees": "named reusable trees with declared params",
    "include": "files whose subtrees this mission uses (paths relative to this file)",
    "run": "runner settings: tick_hz, time_limit_s",
    "world": "world options: start (location, 'random' or {x, y, yaw}), sensor noise, events",
}
LIBRARY_KEYS = {"description", "subtrees", "include"}
"""What an included file may hold: it brings subtrees, not a mission."""
RUN_SETTINGS = {"tick_hz": (float, 1.0, 1000.0), "time_limit_s": (float, 0.1, 86400.0)}
DEFAULT_TICK_HZ = 20.0
DEFAULT_TIME_LIMIT_S = 900.0
MAX_TREE_DEPTH = 32
"""Deepest mission tree, in nodes from the root to a leaf, after subtrees are
expanded (the shipped missions reach 7)."""


@dataclass
class MissionNode:
    """One node as written. ``type`` is a control-node type, a skill name,
    or ``subtree``. ``fields`` holds the options or skill parameters (raw:
    ``${...}`` not yet resolved)."""

    type: str
    loc: Loc
    fields: dict[str, Any] = field(default_factory=dict)
    field_locs: dict[str, Loc] = field(default_factory=dict)
    children: list[MissionNode] = field(default_factory=list)
    subtree: str | None = None
    with_args: dict[str, Any] = field(default_factory=dict)
    call_chain: tuple[str, ...] = ()
    """Subtree names this node was expanded through (outermost first)."""
    path: str = ""
    """The file the node is written in (an included file), "" for the mission's."""

    @property
    def name(self) -> str | None:
        return self.fields.get("name")

    def walk(self):
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class SubtreeDef:
    name: str
    params: list[str]
    tree: MissionNode
    loc: Loc
    path: str = ""
    """The file it is defined in (an included one), "" for the mission's."""


@dataclass
class Mission:
    path: str
    text: str
    name: str
    description: str = ""
    scene: str | None = None
    scene_loc: Loc = Loc(1, 1)
    blackboard: dict[str, Any] = field(default_factory=dict)
    blackboard_locs: dict[str, Loc] = field(default_factory=dict)
    tree: MissionNode | None = None
    subtrees: dict[str, SubtreeDef] = field(default_factory=dict)
    run: dict[str, float] = field(default_factory=dict)
    world: dict[str, Any] = field(default_factory=dict)
    world_loc: Loc = Loc(1, 1)
    included: dict[str, str] = field(default_factory=dict)
    """Every file brought in by ``include`` (directly or not): path -> text,
    recorded with the run so that it can be reproduced."""
    run_locs: dict[str, Loc] = field(default_factory=dict)

    def with_overrides(self, overrides: dict[str, Any]) -> Mission:
        """A copy whose blackboard has ``--set`` values applied."""
        copy = Mission(**{k: getattr(self, k) for k in self.__dataclass_fields__})
        copy.blackboard = {**self.blackboard, **overrides}
        return copy

    def with_scene(self, scene: str) -> Mission:
        """A copy that runs in ``scene`` (a name or a path) instead of its own."""
        copy = Mission(**{k: getattr(self, k) for k in self.__dataclass_fields__})
        copy.scene = scene
        return copy


def port_loc_key(port: Any, value: bool = False) -> str:
    """The :attr:`MissionNode.field_locs` key of a ``ports:`` entry's name
    (or, with ``value``, of the blackboard key it maps to)."""
    return f"ports.{port}" + ("=" if value else "")


def suggest(word: str, options) -> str | None:
    """``did you mean 'pick'?`` for a misspelt name, or None."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else None


class _Parser:
    def __init__(self, path: str, own: bool = True):
        self.path = path
        self.node_path = "" if own else path
        """What nodes record as their file: "" in the mission itself."""
        self.errors: list[Diagnostic] = []

    def error(self, loc: Loc, message: str, hint: str | None = None) -> None:
        self.errors.append(Diagnostic(self.path, loc.line, loc.col, message, hint))

    def node(self, value: Any, loc: Loc) -> MissionNode | None:
        if not isinstance(value, YMap):
            self.error(loc, f"a node must be a one-key mapping such as 'sequence: {{...}}', got {_describe(value)}")
            return None
        if "subtree" in value:
            return self.subtree_ref(value)
        typed = self._type_and_body(value)
        if typed is None:
            return None
        key, body = typed
        node = MissionNode(ALIASES.get(key, key), value.key_loc(key), path=self.node_path)
        spec = CONTROL_NODES.get(node.type)
        child_field = spec.child_field if spec else None
        self._fields(node, body, child_field)
        if child_field == "children":
            self._children(node, key, body)
        elif child_field == "child":
            if "child" not in body:
                self.error(body.loc, f"'{key}' needs a 'child' node")
            else:
                built = self.node(body["child"], body.loc_of("child"))
                if built:
                    node.children.append(built)
        return node

    def _type_and_body(self, value: YMap) -> tuple[str, YMap] | None:
        """The node type as written and its body (an empty body for ``type:``
        with nothing under it), or None after reporting why not."""
        if len(value) != 1:
            keys = ", ".join(map(str, value)) or "nothing"
            self.error(
                value.loc,
                f"a node is a one-key mapping, this one has {len(value)} keys ({keys})",
                "indent the options under the node type",
            )
            return None
        ((key, body),) = value.items()
        key_loc, body_loc = value.key_loc(key), value.loc_of(key)
        if not isinstance(key, str):
            self.error(key_loc, f"node type must be a name, got {key!r}")
            return None
        if body is None:
            body = YMap()
            body.loc, body.key_locs, body.value_locs = body_loc, {}, {}
        if not isinstance(body, YMap):
            self.error(body_loc, f"the body of '{key}' must be a mapping of its options, got {_describe(body)}")
            return None
        return key, body

    @staticmethod
    def _fields(node: MissionNode, body: YMap, child_field: str | None) -> None:
        """Every option but the children, with its position (and each port's)."""
        for name, val in body.items():
            if name == child_field:
                continue
            node.fields[name] = val
            node.field_locs[name] = body.loc_of(name)
            if name == "ports" and isinstance(val, YMap):
                for port in val:
                    node.field_locs[port_loc_key(port)] = val.key_loc(port)
                    node.field_locs[port_loc_key(port, value=True)] = val.loc_of(port)

    def _children(self, node: MissionNode, key: str, body: YMap) -> None:
        children = body.get("children")
        if children is None:
            self.error(
                body.loc if "children" not in body else body.loc_of("children"), f"'{key}' needs a 'children' list"
            )
        elif not isinstance(children, YList):
            self.error(body.loc_of("children"), f"'children' must be a list of nodes, got {_describe(children)}")
        else:
            if not children:
                self.error(body.loc_of("children"), f"'{key}' has no children")
            for i, child in enumerate(children):
                built = self.node(child, children.loc_of(i))
                if built:
                    node.children.append(built)

    def subtree_ref(self, value: YMap) -> MissionNode | None:
        for key in value:
            if key not in SUBTREE_FIELDS:
                self.error(
                    value.key_loc(key),
                    f"unknown field '{key}' in a subtree reference",
                    suggest(str(key), SUBTREE_FIELDS) or "a subtree reference takes subtree, with, name",
                )
        name = value["subtree"]
        if not isinstance(name, str):
            self.error(value.loc_of("subtree"), f"subtree name must be a string, got {_describe(name)}")
            return None
        args = value.get("with", {}) or {}
        if not isinstance(args, dict):
            self.error(value.loc_of("with"), f"'with' must be a mapping of subtree parameters, got {_describe(args)}")
            args = {}
        node = MissionNode("subtree", value.key_loc("subtree"), subtree=name, with_args=dict(args), path=self.node_path)
        if "name" in value:
            node.fields["name"] = value["name"]
        node.field_locs = {k: args.key_loc(k) if isinstance(args, YMap) else value.loc for k in args}
        node.field_locs["subtree"] = value.loc_of("subtree")
        return node


def _describe(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return f"{type(value).__name__} {value!r}"


def parse_mission(text: str, path: str = "<string>") -> Mission:
    """Parse mission text; raise :class:`InputError` with every shape error."""
    mission, errors = read_mission(text, path)
    if errors:
        raise InputError(errors)
    return mission


def read_mission(text: str, path: str = "<string>") -> tuple[Mission, list[Diagnostic]]:
    """Parse mission text into what could be read and the shape errors found
    (nodes with a shape error are left out), so that a validator can report
    the file's other errors too. Unreadable YAML still raises."""
    doc = parse_yaml(text, path)
    p = _Parser(path)
    if not isinstance(doc, YMap):
        loc = loc_of(doc, Loc(1, 1))
        raise InputError(Diagnostic(path, loc.line, loc.col, f"a mission file must be a mapping, got {_describe(doc)}"))
    for key in doc:
        if key not in TOP_LEVEL:
            p.error(doc.key_loc(key), f"unknown top-level key '{key}'", suggest(str(key), TOP_LEVEL))
    mission = _parse_header(doc, path, text, p)
    _parse_blackboard(doc, mission, p)
    _parse_run(doc, mission, p)
    world = doc.get("world", {})
    if world is not None and not isinstance(world, dict):
        p.error(doc.loc_of("world"), "'world' must be a mapping of world options")
    elif world:
        mission.world, mission.world_loc = world, doc.loc_of("world")
    if "tree" not in doc:
        p.error(doc.loc, "missing 'tree' (the root node of the mission)")
    else:
        mission.tree = p.node(doc["tree"], doc.loc_of("tree"))
    subtrees = _subtrees_of(doc, p)
    for sname, sdef in subtrees.items():
        _parse_subtree(str(sname), sdef, subtrees, mission, p)
    own = Path(path).resolve() if not path.startswith("<") else None
    _parse_includes(doc, path, (own,) if own else (), mission, p)
    return mission, p.errors


def _parse_header(doc: YMap, path: str, text: str, p: _Parser) -> Mission:
    """The mission with its name, description and scene."""
    name = doc.get("mission")
    if "mission" not in doc:
        p.error(doc.loc, "missing 'mission' (the mission's name)")
    elif not isinstance(name, str) or not name:
        p.error(doc.loc_of("mission"), "'mission' must be a non-empty string")
    mission = Mission(path=path, text=text, name=str(name or Path(path).stem))
    if isinstance(doc.get("description"), str):
        mission.description = doc["description"]
    if "scene" in doc:
        mission.scene_loc = doc.loc_of("scene")
        if isinstance(doc["scene"], str) and doc["scene"]:
            mission.scene = doc["scene"]
        else:
            p.error(mission.scene_loc, "'scene' must be a scene name such as 'office'")
    return mission


def _parse_blackboard(doc: YMap, mission: Mission, p: _Parser) -> None:
    bb = doc.get("blackboard")
    if bb is None:
        return
    if not isinstance(bb, YMap):
        p.error(doc.loc_of("blackboard"), "'blackboard' must be a mapping of key: value")
        return
    for key, value in bb.items():
        if not isinstance(key, str) or not key.isidentifier():
            p.error(bb.key_loc(key), f"blackboard key {key!r} must be an identifier")
        mission.blackboard[str(key)] = value
        mission.blackboard_locs[str(key)] = bb.key_loc(key)


def _subtrees_of(doc: YMap, p: _Parser) -> YMap:
    subtrees = doc.get("subtrees") or YMap()
    if not isinstance(subtrees, YMap):
        p.error(doc.loc_of("subtrees"), "'subtrees' must be a mapping of name: {params, tree}")
        return YMap()
    return subtrees


def _parse_run(doc: YMap, mission: Mission, p: _Parser) -> None:
    run = doc.get("run") or YMap()
    if not isinstance(run, YMap):
        p.error(doc.loc_of("run"), "'run' must be a mapping (tick_hz, time_limit_s)")
        return
    for key, value in run.items():
        if key not in RUN_SETTINGS:
            p.error(run.key_loc(key), f"unknown run setting '{key}'", suggest(str(key), RUN_SETTINGS))
            continue
        _, lo, hi = RUN_SETTINGS[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
            p.error(run.loc_of(key), f"'{key}' must be a number in [{lo}, {hi}], got {value!r}", number_hint(value))
            continue
        mission.run[key] = float(value)
        mission.run_locs[key] = run.loc_of(key)


def _parse_subtree(name: str, sdef: Any, subtrees: YMap, mission: Mission, p: _Parser) -> None:
    loc = subtrees.key_loc(name)
    if not isinstance(sdef, YMap):
        p.error(subtrees.loc_of(name), f"subtree '{name}' must be a mapping with 'tree' (and 'params')")
        return
    for key in sdef:
        if key not in ("params", "tree", "description"):
            p.error(
                sdef.key_loc(key), f"unknown field '{key}' in subtree '{name}'", suggest(str(key), ("params", "tree"))
            )
    params = sdef.get("params", []) or []
    if not isinstance(params, list) or not all(isinstance(x, str) and x.isidentifier() for x in params):
        p.error(sdef.loc_of("params"), "'params' must be a list of parameter names")
        params = []
    if "tree" not in sdef:
        p.error(sdef.loc, f"subtree '{name}' needs a 'tree'")
        return
    tree = p.node(sdef["tree"], sdef.loc_of("tree"))
    if tree:
        mission.subtrees[name] = SubtreeDef(name, list(params), tree, loc, p.node_path)


def _parse_includes(doc: YMap, path: str, stack: tuple[Path, ...], mission: Mission, p: _Parser) -> None:
    """Bring in the subtrees of the files ``doc`` includes (relative to
    ``path``, the file ``doc`` was read from), depth first. A file met
    twice (two files include a third) is read once; a file that includes
    itself, directly or not, is a cycle; a subtree name defined twice is a
    clash. Both are errors at the including line."""
    if "include" not in doc:
        return
    entries = doc["include"]
    if not isinstance(entries, YList):
        p.error(doc.loc_of("include"), "'include' must be a list of file paths (relative to this file)")
        return
    base = os.path.dirname(path) if not path.startswith("<") else ""
    for i, rel in enumerate(entries):
        loc = entries.loc_of(i)
        if not isinstance(rel, str) or not rel:
            p.error(loc, f"an include must be a file path, got {_describe(rel)}")
            continue
        shown = os.path.normpath(os.path.join(base, rel))
        target = Path(shown).resolve()
        if target in stack:
            chain = [str(s) for s in stack[stack.index(target) :]] + [str(target)]
            p.error(loc, f"include cycle: {' -> '.join(os.path.relpath(c) for c in chain)}")
            continue
        if shown in mission.included:
            continue
        if not target.is_file():
            p.error(loc, f"cannot include '{rel}': no such file", f"paths are relative to {base or '.'}/")
            continue
        try:
            text = read_text(target)
            lib = parse_yaml(text, shown)
        except InputError as exc:
            p.errors.extend(exc.diagnostics)
            continue
        mission.included[shown] = text
        _parse_library(lib, shown, stack + (target,), mission, p, loc, rel)


def _parse_library(
    doc: Any,
    path: str,
    stack: tuple[Path, ...],
    mission: Mission,
    including: _Parser,
    include_loc: Loc,
    as_written: str,
) -> None:
    """One included file: its own includes, then its subtrees; its errors
    point into it, a clashing name at the line that included it."""
    p = _Parser(path, own=False)
    if not isinstance(doc, YMap):
        p.error(Loc(1, 1), f"an included file must be a mapping with 'subtrees', got {_describe(doc)}")
        including.errors.extend(p.errors)
        return
    for key in doc:
        if key not in LIBRARY_KEYS:
            p.error(
                doc.key_loc(key),
                f"'{key}' in an included file: it holds only {', '.join(sorted(LIBRARY_KEYS))}",
                suggest(str(key), LIBRARY_KEYS),
            )
    _parse_includes(doc, path, stack, mission, p)
    subtrees = _subtrees_of(doc, p)
    for name in subtrees:
        first = mission.subtrees.get(str(name))
        if first is not None:
            where = f"{first.path or mission.path}:{first.loc.line}:{first.loc.col}"
            including.error(
                include_loc, f"subtree '{name}' of '{as_written}' is already defined (at {where})", "rename one of them"
            )
            continue
        _parse_subtree(str(name), subtrees[name], subtrees, mission, p)
    including.errors.extend(p.errors)


def load_mission(path: str | Path) -> Mission:
    """Read, parse and shape-check a mission file.

    A bare name that is no file here (``deliver_parcel``) is a shipped
    mission: ``reparto run deliver_parcel`` works from any folder.
    """
    mission, errors = read_mission_file(path)
    if errors:
        raise InputError(errors)
    return mission


def read_mission_file(path: str | Path) -> tuple[Mission, list[Diagnostic]]:
    """:func:`read_mission` of a file (or a shipped mission's name, as
    :func:`load_mission`): what could be read, and the shape errors."""
    if not Path(path).exists():
        shipped = shipped_mission(str(path))
        if shipped is None and is_mission_name(str(path)):
            raise InputError(
                Diagnostic(
                    str(path), 1, 1, "no such file or shipped mission", "shipped: " + ", ".join(shipped_missions())
                )
            )
        path = shipped or path
    return read_mission(read_text(path), str(path))


# --- subtree expansion ---------------------------------------------------


def substitute(value: Any, args: dict[str, Any]) -> Any:
    """Replace ``${param}`` of a subtree's declared params by the call's
    arguments; other references stay for run time."""
    if isinstance(value, str):
        m = REF_PATTERN.fullmatch(value)
        if m and m.group(1) in args:
            return args[m.group(1)]
        return REF_PATTERN.sub(lambda mm: str(args[mm.group(1)]) if mm.group(1) in args else mm.group(0), value)
    if isinstance(value, list):
        return [substitute(v, args) for v in value]
    if isinstance(value, dict):
        return {k: substitute(v, args) for k, v in value.items()}
    return value


def expand(mission: Mission) -> tuple[MissionNode | None, list[Diagnostic]]:
    """Inline every subtree reference; report unknown and recursive subtrees
    and wrong ``with`` arguments. The result has no ``subtree`` nodes except
    as the wrapper that keeps the subtree visible in the tree."""
    errors: list[Diagnostic] = []

    def err(node: MissionNode, loc: Loc, msg: str, hint: str | None = None):
        errors.append(Diagnostic(node.path or mission.path, loc.line, loc.col, msg, hint))

    too_deep: list[bool] = []

    def visit(node: MissionNode, args: dict, chain: tuple[str, ...], depth: int = 1) -> MissionNode | None:
        if depth > MAX_TREE_DEPTH:
            if not too_deep:
                too_deep.append(True)
                err(
                    node,
                    node.loc,
                    f"the tree is nested more than {MAX_TREE_DEPTH} nodes deep"
                    + (f" (via subtrees {' -> '.join(chain)})" if chain else ""),
                    "the limit of a mission tree",
                )
            return None
        if node.type == "subtree":
            name = str(node.subtree)
            sdef = mission.subtrees.get(name)
            loc = node.field_locs.get("subtree", node.loc)
            if sdef is None:
                err(node, loc, f"unknown subtree '{name}'", suggest(name, mission.subtrees))
                return None
            if name in chain:
                err(node, loc, f"recursive subtree '{name}' (via {' -> '.join(chain + (name,))})")
                return None
            call_args = {k: substitute(v, args) for k, v in node.with_args.items()}
            for k in call_args:
                if k not in sdef.params:
                    err(
                        node,
                        node.field_locs.get(k, loc),
                        f"subtree '{name}' has no parameter '{k}'",
                        suggest(k, sdef.params) or f"its params: {', '.join(sdef.params) or 'none'}",
                    )
            missing = [k for k in sdef.params if k not in call_args]
            for k in missing:
                err(node, loc, f"subtree '{name}' needs parameter '{k}' (give it under 'with')")
            if missing:
                return None
            body = visit(sdef.tree, call_args, chain + (name,), depth + 1)
            if body is None:
                return None
            label = node.name or " ".join([name] + [f"{k}={v}" for k, v in call_args.items()])
            wrapper = MissionNode("subtree", node.loc, {"name": label}, {}, [body], name, call_args, chain, node.path)
            return wrapper
        out = MissionNode(
            node.type,
            node.loc,
            substitute(node.fields, args),
            dict(node.field_locs),
            [],
            call_chain=chain,
            path=node.path,
        )
        for child in node.children:
            built = visit(child, args, chain, depth + 1)
            if built:
                out.children.append(built)
        return out

    root = visit(mission.tree, {}, ()) if mission.tree else None
    return root, errors
