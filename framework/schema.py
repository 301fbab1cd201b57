"""JSON Schema of the mission format, generated from the node table and the
installed skills, so editors (yaml-language-server) can complete and check
missions. Put ``# yaml-language-server: $schema=mission.schema.json`` at
the top of a mission after ``reparto schema -o mission.schema.json``.
"""

from __future__ import annotations

from typing import Any

from .mission import RUN_SETTINGS, TOP_LEVEL
from .nodes import ALIASES, CONTROL_NODES
from .registry import Registry
from .skill import KEY_PATTERN, REQUIRED, Param, Skill

_JSON_TYPES = {int: "integer", float: "number", str: "string", bool: "boolean", list: "array", dict: "object"}
_REF = {"type": "string", "pattern": r"\$\{[A-Za-z_][A-Za-z0-9_./]*\}"}


def param_schema(param: Param) -> dict[str, Any]:
    """One parameter; any parameter may also be a ``${name}`` reference."""
    types = sorted({_JSON_TYPES[t] for t in param.types if t in _JSON_TYPES})
    own: dict[str, Any] = {"type": types[0] if len(types) == 1 else types}
    if param.min is not None:
        own["minimum"] = param.min
    if param.max is not None:
        own["maximum"] = param.max
    if param.choices is not None:
        own["enum"] = list(param.choices)
    desc = param.doc + (f" [{param.unit}]" if param.unit else "")
    out: dict[str, Any] = {"anyOf": [own, _REF]} if "string" not in types or param.choices else own
    if desc:
        out["description"] = desc
    if param.default is not REQUIRED and param.default is not None:
        out["default"] = param.default
    return out


def ports_schema(cls: type[Skill]) -> dict[str, Any]:
    """A skill node's ``ports:``: each declared port -> a blackboard key name."""
    declared = {**cls.reads, **cls.writes}
    return {"type": "object", "additionalProperties": False,
            "description": "store ports under other blackboard keys (port: key)",
            "properties": {port: {"type": "string", "pattern": "^" + KEY_PATTERN.pattern + "$",
                                  **({"description": decl.doc} if decl.doc else {})}
                           for port, decl in declared.items()}}


def _body(params: dict[str, Param], extra: dict[str, Any] | None = None, doc: str = "") -> dict[str, Any]:
    props = {k: param_schema(p) for k, p in params.items()}
    props.update(extra or {})
    required = [k for k, p in params.items() if p.required] + [k for k in (extra or {}) if k in ("children", "child")]
    body: dict[str, Any] = {"type": "object", "properties": props, "additionalProperties": False}
    if required:
        body["required"] = required
    else:
        body = {"anyOf": [body, {"type": "null"}]}
    if doc:
        body["description"] = doc
    return body


def _node(key: str, body: dict[str, Any]) -> dict[str, Any]:
    return {"type": "object", "properties": {key: body}, "required": [key], "additionalProperties": False}


def skill_summary(cls: type[Skill]) -> dict[str, Any]:
    """Parameters and ports of a skill, as plain data."""
    return {
        "doc": (cls.__doc__ or "").strip(),
        "params": {k: {"type": p.type_name(), "default": None if p.required else p.default, "required": p.required,
                       "min": p.min, "max": p.max, "choices": p.choices, "unit": p.unit, "doc": p.doc,
                       "refers": p.refers} for k, p in cls.params.items()},
        "reads": {k: v.doc for k, v in cls.reads.items()},
        "writes": {k: v.doc for k, v in cls.writes.items()},
    }


def mission_schema(registry: Registry) -> dict[str, Any]:
    """The whole schema (draft 2020-12)."""
    node_ref = {"$ref": "#/$defs/node"}
    variants = []
    for key, spec in CONTROL_NODES.items():
        extra = {"children": {"type": "array", "items": node_ref, "minItems": 1}} if spec.kind == "composite" else (
            {"child": node_ref} if spec.kind == "decorator" else {})
        for name in [key] + [a for a, target in ALIASES.items() if target == key]:
            variants.append(_node(name, _body(spec.fields, extra, spec.doc)))
    for name in registry.names():
        cls = registry.get(name)
        params = {"name": Param(str, default=None, doc="display name of the node")} | cls.params
        variants.append(_node(name, _body(params, {"ports": ports_schema(cls)}, (cls.__doc__ or "").strip().split("\n")[0])))
    variants.append({"type": "object", "required": ["subtree"], "additionalProperties": False,
                     "properties": {"subtree": {"type": "string"}, "with": {"type": "object"},
                                    "name": {"type": "string"}}})
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "Reparto mission",
        "type": "object",
        "required": ["mission", "tree"],
        "additionalProperties": False,
        "properties": {
            "mission": {"type": "string", "description": TOP_LEVEL["mission"]},
            "description": {"type": "string"},
            "scene": {"type": "string", "description": TOP_LEVEL["scene"]},
            "blackboard": {"type": "object", "description": TOP_LEVEL["blackboard"]},
            "tree": node_ref,
            "subtrees": {"type": "object", "additionalProperties": {
                "type": "object", "required": ["tree"], "additionalProperties": False,
                "properties": {"params": {"type": "array", "items": {"type": "string"}}, "tree": node_ref,
                               "description": {"type": "string"}}}},
            "run": {"type": "object", "additionalProperties": False,
                    "properties": {k: {"type": "number", "minimum": lo, "maximum": hi}
                                   for k, (_, lo, hi) in RUN_SETTINGS.items()}},
            "world": {"type": "object", "description": TOP_LEVEL["world"]},
            "include": {"type": "array", "items": {"type": "string"}, "description": TOP_LEVEL["include"]},
        },
        "$defs": {"node": {"oneOf": variants}},
    }
