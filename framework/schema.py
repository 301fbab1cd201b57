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
from .skill import FAILURE_PORT, KEY_PATTERN, REQUIRED, Param, Skill

_JSON_TYPES = {int: "integer", float: "number", str: "string", bool: "boolean", list: "array", dict: "object"}
_REF = {"type": "string", "pattern": r"\$\{[A-Za-z_][A-Za-z0-9_./]*\}"}


def param_schema(param: Param) -> dict[str, Any]:
    """One parameter; any parameter may also be a ``${name}`` reference."""
    own = _value_schema(param)
    desc = own.pop("description", "")
    strings = str in param.types
    out: dict[str, Any] = {"anyOf": [own, _REF]} if not strings or param.choices else own
    if desc:
        out["description"] = desc
    if param.default is not REQUIRED and param.default is not None:
        out["default"] = param.default
    return out


def ports_schema(cls: type[Skill]) -> dict[str, Any]:
    """A skill node's ``ports:``: each declared port -> a blackboard key name."""
    declared = {**cls.reads, **cls.writes}
    return {
        "type": "object",
        "additionalProperties": False,
        "description": "store ports under other blackboard keys (port: key)",
        "properties": {
            port: {
                "type": "string",
                "pattern": "^" + KEY_PATTERN.pattern + "$",
                **({"description": _port_doc(cls, port, decl.doc)} if decl.doc else {}),
            }
            for port, decl in declared.items()
        },
    }


def _port_doc(cls: type[Skill], port: str, doc: str) -> str:
    """A port's doc; the failure port's names the skill's codes."""
    return f"{doc}: {', '.join(cls.failure_codes())}" if port == FAILURE_PORT else doc


def _value_schema(param: Param) -> dict[str, Any]:
    """A parameter's value alone (no ``${...}`` alternative): list items,
    mapping fields and world options."""
    types = sorted({_JSON_TYPES[t] for t in param.types if t in _JSON_TYPES})
    out: dict[str, Any] = {"type": types[0] if len(types) == 1 else types}
    if param.min is not None:
        out["minimum"] = param.min
    if param.max is not None:
        out["maximum"] = param.max
    if param.choices is not None:
        out["enum"] = list(param.choices)
    if param.items is not None:
        out["items"] = _value_schema(param.items)
    if param.length is not None:
        out["minItems"] = out["maxItems"] = param.length
    if param.fields is not None:
        out = _with_fields(out, param.fields)
    desc = param.doc + (f" [{param.unit}]" if param.unit else "")
    if desc:
        out["description"] = desc
    return out


def _with_fields(own: dict[str, Any], fields: dict[str, Param]) -> dict[str, Any]:
    """``own`` whose mapping alternative has exactly ``fields``."""
    obj = {
        "type": "object",
        "properties": {k: _value_schema(p) for k, p in fields.items()},
        "additionalProperties": False,
    }
    required = [k for k, p in fields.items() if p.required]
    if required:
        obj["required"] = required
    others = [t for t in (own["type"] if isinstance(own["type"], list) else [own["type"]]) if t != "object"]
    if not others:
        return {**own, **obj}
    rest = {k: v for k, v in own.items() if k != "type"}
    return {"anyOf": [{"type": others[0] if len(others) == 1 else others, **rest}, obj]}


def world_schema() -> dict[str, Any]:
    """The ``world:`` section from the simulator's typed options (any
    mapping when the simulator is not installed)."""
    try:
        from .sim.options import WORLD_OPTIONS
    except ImportError:
        return {"type": "object", "description": TOP_LEVEL["world"]}
    return {
        "type": "object",
        "description": TOP_LEVEL["world"],
        "additionalProperties": False,
        "properties": {k: _value_schema(p) for k, p in WORLD_OPTIONS.items()},
    }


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
    """Parameters, ports and failure codes of a skill, as plain data."""
    return {
        "doc": (cls.__doc__ or "").strip(),
        "params": {
            k: {
                "type": p.type_name(),
                "default": None if p.required else p.default,
                "required": p.required,
                "min": p.min,
                "max": p.max,
                "choices": p.choices,
                "unit": p.unit,
                "doc": p.doc,
                "refers": p.refers,
            }
            for k, p in cls.params.items()
        },
        "reads": {k: v.doc for k, v in cls.reads.items()},
        "writes": {k: v.doc for k, v in cls.writes.items()},
        "failures": cls.failure_codes(),
    }


def mission_schema(registry: Registry) -> dict[str, Any]:
    """The whole schema (draft 2020-12)."""
    node_ref = {"$ref": "#/$defs/node"}
    variants = []
    for key, spec in CONTROL_NODES.items():
        extra = (
            {"children": {"type": "array", "items": node_ref, "minItems": 1}}
            if spec.kind == "composite"
            else ({"child": node_ref} if spec.kind == "decorator" else {})
        )
        for name in [key] + [a for a, target in ALIASES.items() if target == key]:
            variants.append(_node(name, _body(spec.fields, extra, spec.doc)))
    for name in registry.names():
        cls = registry[name]
        params = {"name": Param(str, default=None, doc="display name of the node")} | cls.params
        variants.append(
            _node(name, _body(params, {"ports": ports_schema(cls)}, (cls.__doc__ or "").strip().split("\n")[0]))
        )
    variants.append(
        {
            "type": "object",
            "required": ["subtree"],
            "additionalProperties": False,
            "properties": {"subtree": {"type": "string"}, "with": {"type": "object"}, "name": {"type": "string"}},
        }
    )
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
            "subtrees": {
                "type": "object",
                "additionalProperties": {
                    "type": "object",
                    "required": ["tree"],
                    "additionalProperties": False,
                    "properties": {
                        "params": {"type": "array", "items": {"type": "string"}},
                        "tree": node_ref,
                        "description": {"type": "string"},
                    },
                },
            },
            "run": {
                "type": "object",
                "additionalProperties": False,
                "properties": {
                    k: {"type": "number", "minimum": lo, "maximum": hi} for k, (_, lo, hi) in RUN_SETTINGS.items()
                },
            },
            "world": world_schema(),
            "include": {"type": "array", "items": {"type": "string"}, "description": TOP_LEVEL["include"]},
        },
        "$defs": {"node": {"oneOf": variants}},
    }


# ------------------------------------------------------------------ scenes


def _vec(n: int, minimum: float | None = None, doc: str = "") -> dict[str, Any]:
    item: dict[str, Any] = {"type": "number"} | ({"minimum": minimum} if minimum is not None else {})
    return {"type": "array", "items": item, "minItems": n, "maxItems": n, "description": doc}


def _strict(properties: dict[str, Any], required: tuple[str, ...] = (), doc: str = "") -> dict[str, Any]:
    return {
        "type": "object",
        "additionalProperties": False,
        "required": list(required),
        "properties": properties,
        "description": doc,
    }


def scene_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of scene files, for editors.

    It mirrors the checks of :func:`reparto.framework.scene.load_scene`
    (keys, types, ranges); what needs the whole scene (a parcel's table
    exists, an obstacle removed was added, geometry) only the loader checks.
    """
    from .robot import shipped_robots
    from .scene import EVENT_KINDS, SIDES

    name = {"type": "string", "pattern": "^[A-Za-z0-9_]+$"}
    pose = _vec(3, doc="[x_m, y_m, yaw_deg] in the world frame")
    box = _strict(
        {
            "name": name,
            "center": _vec(2, doc="[x_m, y_m] of the box's centre"),
            "size": _vec(3, 0.01, "[x_m, y_m, z_m]"),
            "yaw_deg": {"type": "number"},
            "color": _vec(3, 0.0, "RGB, 0..1"),
        },
        ("center", "size"),
    )
    table = _strict(
        {
            "center": _vec(2, doc="[x_m, y_m]"),
            "size": _vec(2, 0.2, "[x_m, y_m] of the top"),
            "height_m": {"type": "number", "minimum": 0.08, "maximum": 0.5},
            "approach_from": {"enum": sorted(SIDES)},
            "approach_gap_m": {"type": "number", "minimum": 0.0, "maximum": 2.0},
            "place_size": _vec(2, 0.02, "[x_m, y_m] of the place zone"),
        },
        ("center", "size", "height_m", "approach_from"),
    )
    event_kinds = {"kidnap": pose, "add_obstacle": box, "remove_obstacle": name}
    event = {
        "oneOf": [
            _strict({"at_s": {"type": "number", "minimum": 0.0}, kind: event_kinds[kind]}, ("at_s", kind))
            for kind in EVENT_KINDS
        ]
    }
    properties = {
        "scene": name | {"description": "the scene's name (missions refer to it)"},
        "description": {"type": "string"},
        "extends": {"type": "string", "description": "a scene name or path this one changes"},
        "robot": {
            "type": "string",
            "enum": shipped_robots(),
            "description": "the robot that works in the scene (scenes/robots/NAME/robot.yaml); "
            "default: the only one shipped",
        },
        "map": {"type": "string", "description": "map YAML, relative to this file"},
        "floor": _strict({"size": _vec(2, 1.0, "[x_m, y_m]")}, ("size",)),
        "walls": _strict(
            {
                "height_m": {"type": "number", "minimum": 0.1, "maximum": 5.0},
                "thickness_m": {"type": "number", "minimum": 0.02, "maximum": 1.0},
                "segments": {"type": "array", "items": _vec(4, doc="[x0, y0, x1, y1] in m")},
            },
            ("segments",),
        ),
        "furniture": {"type": "array", "items": box, "description": "static boxes (in the map)"},
        "obstacles": {"type": "array", "items": box, "description": "boxes the map does not know"},
        "tables": {"type": "object", "propertyNames": name, "additionalProperties": table},
        "locations": {"type": "object", "propertyNames": name, "additionalProperties": pose},
        "markers": _strict(
            {
                "marker_length_m": {"type": "number", "minimum": 0.01},
                "parcel_size_m": {"type": "number", "minimum": 0.02, "maximum": 0.07},
                "parcel_mass_kg": {"type": "number", "minimum": 0.005, "maximum": 0.5},
            }
        ),
        "parcels": {
            "type": "array",
            "items": _strict(
                {
                    "id": {
                        "type": "integer",
                        "minimum": 0,
                        "maximum": 49,
                        "description": "marker id in DICT_4X4_50 (0..49)",
                    },
                    "table": name,
                    "offset": _vec(2, doc="[x_m, y_m] from the table's centre"),
                    "yaw_deg": {"type": "number"},
                },
                ("id", "table"),
            ),
        },
        "events": {"type": "array", "items": event},
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "Reparto scene",
        "type": "object",
        "additionalProperties": False,
        "properties": properties,
        "if": {"not": {"required": ["extends"]}},
        "then": {"required": ["scene"]},
    }
