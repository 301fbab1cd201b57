"""Semantic validation of a mission: every error before anything runs.

After :mod:`~reparto.framework.mission` has checked the shape, this module
checks the meaning, against the installed skills and the mission's scene:

* node types and skill names (with "did you mean"),
* options and skill parameters: unknown, missing, ill-typed, out of range,
* ``${name}`` references: defined by the mission's blackboard, a ``--set``,
  a ``set`` node, or a blackboard key some skill in the tree writes,
* a ``check`` on a key only skills' failure ports write compares with
  failure codes those skills declare,
* subtrees: unknown, recursive, wrong ``with`` arguments,
* the scene: it exists and loads, and names the locations, tables and
  marker ids the mission uses.

:func:`check_mission` returns the list of diagnostics; :func:`load_and_check`
raises one :class:`InputError` with all of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import Diagnostic, InputError
from .mission import DEFAULT_TICK_HZ, Mission, MissionNode, expand, port_loc_key, read_mission_file, suggest
from .nodes import CONTROL_NODES
from .registry import Registry, installed
from .scene import find_scene, is_scene_file, load_scene_checked, scene_search_path
from .skill import FAILURE_PORT, KEY_PATTERN, REF_PATTERN, Param, Skill, find_references, malformed_references
from .world import Pose2D
from .yamlsrc import Loc


@dataclass
class _Context:
    mission: Mission
    registry: Registry
    scene: Any = None
    errors: list[Diagnostic] = field(default_factory=list)
    runtime_keys: set[str] = field(default_factory=set)
    failure_keys: dict[str, dict[str, set[str]]] = field(default_factory=dict)
    """Key -> {skill -> its failure codes} for the keys failure ports write."""
    value_keys: set[str] = field(default_factory=set)
    """Keys something other than a failure port writes."""
    path: str = ""
    """The file of the node being checked (an included one), "" for the mission's."""

    def err(self, loc: Loc, message: str, hint: str | None = None) -> None:
        d = Diagnostic(self.path or self.mission.path, loc.line, loc.col, message, hint)
        if d not in self.errors:
            self.errors.append(d)


def load_scene_for(mission: Mission):
    """Load the mission's scene; raise :class:`InputError` located at the
    ``scene:`` line if it cannot be found (its own errors point into it)."""
    path = find_scene(str(mission.scene), mission.path)
    if path is None:
        loc = mission.scene_loc
        raise InputError(
            Diagnostic(mission.path, loc.line, loc.col, f"unknown scene '{mission.scene}'", _scene_hint(mission))
        )
    return load_scene_checked(path)


def _scene_hint(mission: Mission) -> str | None:
    names = {
        p.stem for d in scene_search_path(mission.path) if d.is_dir() for p in d.glob("*.yaml") if is_scene_file(p)
    }
    return suggest(str(mission.scene), names) or (f"known scenes: {', '.join(sorted(names))}" if names else None)


def check_mission(mission: Mission, registry: Registry | None = None, *, check_scene: bool = True) -> list[Diagnostic]:
    """All semantic errors of ``mission`` (empty list when it is valid)."""
    return _check(mission, registry, check_scene).errors


def _check(mission: Mission, registry: Registry | None, check_scene: bool) -> _Context:
    ctx = _Context(mission, registry or installed())
    if check_scene and mission.scene:
        try:
            ctx.scene = load_scene_for(mission)
        except InputError as exc:
            ctx.errors.extend(exc.diagnostics)
        except ImportError:
            ctx.scene = None
    root, errors = expand(mission)
    ctx.errors.extend(errors)
    if root is None:
        return ctx
    for node in root.walk():
        ctx.runtime_keys |= _keys_written(node, ctx.registry)
        _note_failure_port(node, ctx)
    for node in root.walk():
        ctx.path = node.path
        _check_node(node, ctx)
    ctx.path = ""
    _check_world(ctx)
    return ctx


def _keys_written(node: MissionNode, registry: Registry) -> set[str]:
    cls = registry.get(node.type)
    if cls is not None:
        ports = mapped_ports(node, cls)
        return {ports[port] for port in cls.writes}
    if node.type == "set" and isinstance(node.fields.get("key"), str):
        return {node.fields["key"]}
    return set()


def _note_failure_port(node: MissionNode, ctx: _Context) -> None:
    """Record which keys hold failure codes (and whose) and which hold values."""
    cls = ctx.registry.get(node.type)
    if cls is None:
        ctx.value_keys |= _keys_written(node, ctx.registry)
        return
    ports = mapped_ports(node, cls)
    ctx.failure_keys.setdefault(ports[FAILURE_PORT], {}).setdefault(node.type, set(cls.failure_codes()))
    ctx.value_keys |= {ports[port] for port in cls.writes if port != FAILURE_PORT}


def _check_failure_codes(node: MissionNode, ctx: _Context) -> None:
    """A ``check`` of a key that only failure ports write compares it with
    codes one of those skills declares (``==``, ``!=``, ``in``): a
    misspelt code would make the branch silently never (or always) taken."""
    key = node.fields.get("key")
    writers = ctx.failure_keys.get(key) if isinstance(key, str) else None
    if not writers or key in ctx.value_keys or key in ctx.mission.blackboard:
        return
    op = node.fields.get("op", "==")
    loc = node.field_locs.get("value", node.loc)
    if op not in ("==", "!=", "in"):
        ctx.err(
            node.field_locs.get("op", node.loc), f"check: '{key}' holds failure codes: compare it with ==, != or in"
        )
        return
    value = node.fields.get("value", True)
    codes = set().union(*writers.values())
    for code in value if op == "in" and isinstance(value, list) else [value]:
        if isinstance(code, str) and find_references(code):
            continue  # known only at run time
        if code not in codes:
            who = ", ".join(sorted(writers))
            ctx.err(
                loc,
                f"check: {code!r} is not a failure code of any writer of '{key}' ({who})",
                suggest(str(code), codes) or f"their codes: {', '.join(sorted(codes))}",
            )


def mapped_ports(node: MissionNode, cls: type[Skill]) -> dict[str, str]:
    """Every declared port of a skill node -> the blackboard key it uses:
    its ``ports:`` entry when that is a valid key, else the port's name."""
    given = node.fields.get("ports")
    given = given if isinstance(given, dict) else {}
    out = {}
    for port in {**cls.reads, **cls.writes}:
        key = given.get(port, port)
        out[port] = key if isinstance(key, str) and KEY_PATTERN.fullmatch(key) else port
    return out


def _check_ports(node: MissionNode, cls: type[Skill], ctx: _Context) -> None:
    """``ports:`` names declared ports and maps them to key names; every
    read that is not optional is written by something under its key."""
    what = f"skill '{node.type}'"
    given = node.fields.get("ports")
    declared = {**cls.reads, **cls.writes}
    if given is not None and not isinstance(given, dict):
        ctx.err(
            node.field_locs.get("ports", node.loc),
            f"{what}: 'ports' must be a mapping of port: blackboard key, got {type(given).__name__} {given!r}",
        )
    for port, key in given.items() if isinstance(given, dict) else ():
        if port not in declared:
            ctx.err(
                node.field_locs.get(port_loc_key(port), node.loc),
                f"{what} has no port '{port}'",
                suggest(str(port), declared) or f"its ports: {', '.join(sorted(declared)) or 'none'}",
            )
        elif not isinstance(key, str) or not KEY_PATTERN.fullmatch(key):
            ctx.err(
                node.field_locs.get(port_loc_key(port, value=True), node.loc),
                f"{what} port '{port}': a port maps to a blackboard key name such as 'route_out', got {key!r}",
            )
    ports = mapped_ports(node, cls)
    for port, decl in cls.reads.items():
        key = ports[port]
        if decl.optional or key in ctx.mission.blackboard or key in ctx.runtime_keys:
            continue
        remapped = key != port
        loc = node.field_locs.get(port_loc_key(port, value=True), node.loc) if remapped else node.loc
        via = f" (its port '{port}')" if remapped else ""
        known = set(ctx.mission.blackboard) | ctx.runtime_keys
        ctx.err(
            loc,
            f"{what} reads '{key}'{via} but nothing in the mission writes it",
            suggest(key, known) or "add a node that writes it, or map the port with 'ports:'",
        )


def _check_node(node: MissionNode, ctx: _Context) -> None:
    if node.type == "subtree":
        return
    spec = CONTROL_NODES.get(node.type)
    if spec is not None:
        params, what = spec.fields, f"'{node.type}'"
    else:
        cls = ctx.registry.get(node.type)
        if cls is None:
            options = list(CONTROL_NODES) + ctx.registry.names()
            ctx.err(node.loc, f"unknown skill '{node.type}'", suggest(node.type, options) or "see 'reparto skills'")
            return
        params, what = {"name": Param(str, default=None)} | cls.params, f"skill '{node.type}'"
        _check_ports(node, cls, ctx)
    for key, value in node.fields.items():
        loc = node.field_locs.get(key, node.loc)
        if key == "ports" and spec is None:
            continue
        if key not in params:
            ctx.err(
                loc,
                f"{what} has no parameter '{key}'",
                suggest(str(key), params) or f"it takes: {', '.join(k for k in params if k != 'name') or 'none'}",
            )
            continue
        _check_value(key, value, params[key], loc, what, ctx)
    for key, param in params.items():
        if param.required and key not in node.fields:
            ctx.err(node.loc, f"{what} needs parameter '{key}'" + (f" ({param.doc})" if param.doc else ""))
    if node.type == "check" and node.fields.get("op") in ("exists", "missing"):
        return
    value = node.fields.get("value")
    if node.type == "check" and node.fields.get("op") == "in" and not isinstance(value, list) and not _is_ref(value):
        ctx.err(node.field_locs.get("value", node.loc), "check: 'in' compares with a list of values, such as [a, b]")
    if node.type == "check":
        _check_failure_codes(node, ctx)
    if node.type == "check" and isinstance(node.fields.get("key"), str):
        _check_ref(node.fields["key"], node.field_locs.get("key", node.loc), ctx)


def _is_ref(value: Any) -> bool:
    return isinstance(value, str) and REF_PATTERN.fullmatch(value) is not None


def _check_ref(name: str, loc: Loc, ctx: _Context) -> bool:
    """Report ``name`` if nothing defines it; True when it is static."""
    bb = ctx.mission.blackboard
    if name in bb:
        return True
    if name not in ctx.runtime_keys:
        known = set(bb) | ctx.runtime_keys
        ctx.err(
            loc,
            f"undefined blackboard value '${{{name}}}'",
            suggest(name, known) or "define it under 'blackboard:' or pass --set",
        )
    return False


def _check_value(key: str, value: Any, param: Param, loc: Loc, what: str, ctx: _Context) -> None:
    bad = malformed_references(value)
    if bad:
        ctx.err(
            loc,
            f"{what} parameter '{key}': malformed reference {bad[0]!r}",
            "a reference is ${name}: a letter or '_', then letters, digits, '_', '.', '/'",
        )
        return
    refs = find_references(value)
    static = all([_check_ref(r, loc, ctx) for r in sorted(refs)])
    if refs and not static:
        return  # known only at run time; the skill re-checks when it starts
    if isinstance(value, str) and refs:
        m = REF_PATTERN.fullmatch(value)
        value = (
            ctx.mission.blackboard[m.group(1)]
            if m
            else REF_PATTERN.sub(lambda mm: str(ctx.mission.blackboard[mm.group(1)]), value)
        )
    if value is None and param.default is None:
        return
    problem = param.check(value)
    via = f" (from ${{{sorted(refs)[0]}}})" if refs else ""
    if problem:
        ctx.err(loc, f"{what} parameter '{key}': {problem}{via}")
        return
    if param.refers and ctx.scene is not None:
        _check_scene_name(key, value, param.refers, loc, what, via, ctx)


def _check_scene_name(key: str, value: Any, refers: str, loc: Loc, what: str, via: str, ctx: _Context) -> None:
    scene = ctx.scene
    if refers == "location" and isinstance(value, str):
        known = scene.locations
    elif refers == "table" and isinstance(value, str):
        known = scene.tables
    elif refers == "marker" and isinstance(value, int):
        known = scene.marker_ids
    else:
        return
    if value not in known:
        options = sorted(map(str, known))
        ctx.err(
            loc,
            f"{what} parameter '{key}': scene '{scene.name}' has no {refers} {value!r}{via}",
            suggest(str(value), options) or f"it has: {', '.join(options)}",
        )


def _check_world(ctx: _Context) -> None:
    """The ``world:`` options against their declaration (type, range),
    the start pose against the scene, and the tick rate against the physics
    rate (the world's clock must advance exactly one tick per tick)."""
    try:
        from .sim.options import DEFAULT_PHYSICS_HZ, WORLD_OPTIONS, substeps_per_tick
    except ImportError:  # no simulator installed: options are the backend's business
        return
    world = ctx.mission.world
    for key, value in world.items():
        param = WORLD_OPTIONS.get(key)
        key_loc, loc = _world_locs(world, key, ctx.mission.world_loc)
        if param is None:
            ctx.err(
                key_loc,
                f"unknown world option '{key}'",
                suggest(str(key), WORLD_OPTIONS) or f"options: {', '.join(sorted(WORLD_OPTIONS))}",
            )
            continue
        problem = param.check(value)
        if problem:
            ctx.err(loc, f"world option '{key}': {problem}")
        elif key == "start":
            _check_start(value, loc, ctx)
    physics_hz = world.get("physics_hz", DEFAULT_PHYSICS_HZ)
    tick_hz = ctx.mission.run.get("tick_hz", DEFAULT_TICK_HZ)
    if (
        isinstance(physics_hz, (int, float))
        and not isinstance(physics_hz, bool)
        and physics_hz > 0
        and substeps_per_tick(physics_hz, tick_hz) is None
    ):
        loc = ctx.mission.run_locs.get("tick_hz") or _world_locs(world, "physics_hz", ctx.mission.world_loc)[1]
        divisors = [f"{physics_hz / n:g}" for n in range(1, 41) if physics_hz / n == int(physics_hz / n)][:6]
        ctx.err(
            loc,
            f"tick_hz {tick_hz:g} does not divide physics_hz {physics_hz:g}: the world's clock would "
            "drift from mission time",
            f"use a tick rate such as {', '.join(divisors)}" if divisors else None,
        )


def _world_locs(world, key: str, default: Loc) -> tuple[Loc, Loc]:
    if hasattr(world, "key_loc"):
        return world.key_loc(key), world.loc_of(key)
    return default, default


def _check_start(value: Any, loc: Loc, ctx: _Context) -> None:
    scene = ctx.scene
    if scene is None:
        return
    if isinstance(value, str):
        if value != "random" and value not in scene.locations:
            ctx.err(
                loc,
                f"world start '{value}' is not a location of scene '{scene.name}'",
                suggest(value, scene.locations) or "use a location name, 'random' or {x, y, yaw}",
            )
        return
    pose = Pose2D(float(value["x"]), float(value["y"]), float(value.get("yaw", 0.0)))
    problem = scene.pose_problem(pose)
    if problem:
        ctx.err(
            loc, f"world start {{x: {pose.x:g}, y: {pose.y:g}, yaw: {pose.yaw:g}}} {problem} (scene '{scene.name}')"
        )


def load_and_check(
    path: str | Path, registry: Registry | None = None, overrides: dict | None = None, *, check_scene: bool = True
) -> Mission:
    """Load a mission, apply ``--set`` overrides, validate; raise
    :class:`InputError` with every problem, or return the mission."""
    return load_checked(path, registry, overrides, check_scene=check_scene)[0]


def load_checked(
    path: str | Path,
    registry: Registry | None = None,
    overrides: dict | None = None,
    *,
    check_scene: bool = True,
    scene: str | None = None,
):
    """:func:`load_and_check`, also returning the scene it validated
    against (None without one), so a run loads its scene once. ``scene``
    replaces the mission's ``scene:`` (a name or a path, found as the
    mission's own is)."""
    mission, errors = read_mission_file(path)
    if scene is not None:
        mission = mission.with_scene(scene)
    if overrides:
        unknown = [k for k in overrides if k not in mission.blackboard]
        errors += [
            Diagnostic(
                "--set",
                1,
                1,
                f"'{k}' is not a blackboard key of mission '{mission.name}'",
                suggest(k, mission.blackboard),
            )
            for k in unknown
        ]
        mission = mission.with_overrides({k: v for k, v in overrides.items() if k not in unknown})
    ctx = _check(mission, registry, check_scene)
    errors += ctx.errors
    if errors:
        raise InputError(errors)
    return mission, ctx.scene
