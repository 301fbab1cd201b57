"""The batch file: which runs a batch makes, validated like a mission.

A batch is the product of its lists: missions x scenes x seeds x every
``set`` value x every ``world`` value. :func:`load_batch` checks the whole
file (every error at ``file:line:col``), then every mission against every
scene it will run in, before any run starts, and returns a
:class:`BatchSpec` whose :meth:`~BatchSpec.runs` are the :class:`RunSpec`
of each run. A run is keyed by a hash of its spec and the project version
(``--resume`` skips the keys already done).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import Diagnostic, InputError
from ..mission import suggest
from ..skill import REF_PATTERN
from ..yamlsrc import Loc, YList, YMap, load_yaml

KEEP_LOGS = ("all", "failures", "none")
MAX_RUNS = 100_000
"""Most runs one batch file may expand to (a typo in a range is an error, not a week of compute)."""

TOP_KEYS = {
    "batch": "name of the batch (used in report titles)",
    "description": "free text",
    "mission": "one mission file, relative to the batch file",
    "missions": "a list of mission files, relative to the batch file",
    "scenes": "list of scene names or files: each run in each (default: each mission's own scene)",
    "seeds": "'A..B' (inclusive) or a list of integers",
    "set": "grid over blackboard values: KEY: [values]",
    "world": "grid over world options (start, laser_noise_std_m, ...): KEY: [values]",
    "time_limit_s": "mission time limit of every run, s (default: each mission's)",
    "hang_timeout_s": "wall time after which a run is ended as HUNG, s (default time limit + 120)",
    "keep_logs": "which runs keep their MCAP log: all | failures | none (default failures)",
    "expect": "ground-truth grades: delivered [{parcel, table}], arrived (a location), tolerances",
}
EXPECT_KEYS = {
    "delivered": "list of {parcel: ID, table: NAME}: each parcel must end resting on that table's top",
    "arrived": "a location: the final true pose must be within tolerance of it",
    "arrive_tol_m": "position tolerance of 'arrived', m (default 0.05)",
    "arrive_tol_deg": "heading tolerance of 'arrived', degrees (default 3)",
    "min_clearance_m": "least allowed clearance between the base footprint and the scene, m (default 0: contact fails)",
}
_RANGE = re.compile(r"^\s*(-?\d+)\s*\.\.\s*(-?\d+)\s*$")


@dataclass(frozen=True)
class RunSpec:
    """One run: everything that decides its tick stream."""

    mission: str
    """Absolute path of the mission file."""
    scene: str | None
    """Scene name or absolute path replacing the mission's, or None."""
    seed: int
    overrides: tuple[tuple[str, Any], ...] = ()
    world: tuple[tuple[str, Any], ...] = ()
    time_limit_s: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "mission": self.mission,
            "scene": self.scene,
            "seed": self.seed,
            "overrides": dict(self.overrides),
            "world": dict(self.world),
            "time_limit_s": self.time_limit_s,
        }

    def variant(self) -> str:
        """Everything but the seed, as one readable string (the summary's grouping)."""
        parts = [Path(self.mission).stem]
        if self.scene:
            parts.append(f"scene={Path(self.scene).stem}")
        parts += [f"{k}={_short(v)}" for k, v in self.overrides]
        parts += [f"{k}={_short(v)}" for k, v in self.world]
        return " ".join(parts)

    def key(self, version: str) -> str:
        """Hash of the spec and the project version: the identity ``--resume`` uses."""
        text = json.dumps(self.as_dict() | {"version": version}, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def run_id(self, version: str) -> str:
        """A file-name-safe name: mission, seed and the key."""
        return f"{Path(self.mission).stem}-s{self.seed}-{self.key(version)[:8]}"

    def cli_args(self) -> list[str]:
        """The ``reparto run`` arguments that reproduce this run."""
        args = [self.mission, "--seed", str(self.seed)]
        for k, v in self.overrides:
            args += ["--set", f"{k}={json.dumps(v)}"]
        start = dict(self.world).get("start")
        if start is not None:
            args += ["--start", start]
        if self.time_limit_s is not None:
            args += ["--time-limit", f"{self.time_limit_s:g}"]
        return args


def _short(v: Any) -> str:
    return v if isinstance(v, str) else json.dumps(v, default=str)


@dataclass
class BatchSpec:
    """A validated batch file."""

    name: str
    path: str
    missions: list[str]
    scenes: list[str | None]
    seeds: list[int]
    grid_set: dict[str, list[Any]] = field(default_factory=dict)
    grid_world: dict[str, list[Any]] = field(default_factory=dict)
    time_limit_s: float | None = None
    hang_timeout_s: float | None = None
    keep_logs: str = "failures"
    expect: dict[str, Any] = field(default_factory=dict)
    text: str = ""

    def runs(self) -> list[RunSpec]:
        """Every run, in a stable order (missions, scenes, set, world, then seeds)."""
        set_keys, world_keys = list(self.grid_set), list(self.grid_world)
        out = []
        for mission, scene in itertools.product(self.missions, self.scenes):
            for set_values in itertools.product(*(self.grid_set[k] for k in set_keys)):
                for world_values in itertools.product(*(self.grid_world[k] for k in world_keys)):
                    for seed in self.seeds:
                        out.append(
                            RunSpec(
                                mission,
                                scene,
                                seed,
                                tuple(zip(set_keys, set_values)),
                                tuple(zip(world_keys, world_values)),
                                self.time_limit_s,
                            )
                        )
        return out

    def hang_timeout_for(self, mission_time_limit_s: float) -> float:
        """Wall seconds after which a run counts as hung: its mission time
        limit (a mission runs faster than real time) plus a margin."""
        return self.hang_timeout_s if self.hang_timeout_s is not None else mission_time_limit_s + 120.0


class _Checker:
    def __init__(self, path: str):
        self.path = path
        self.errors: list[Diagnostic] = []

    def err(self, loc: Loc, message: str, hint: str | None = None) -> None:
        self.errors.append(Diagnostic(self.path, loc.line, loc.col, message, hint))


def load_batch(path: str | Path, *, check_missions: bool = True) -> BatchSpec:
    """Read and check a batch file; raise :class:`InputError` with every
    problem (the file's own first, then its missions')."""
    path = Path(path)
    doc = load_yaml(path)
    ck = _Checker(str(path))
    if not isinstance(doc, YMap):
        raise InputError(Diagnostic(str(path), 1, 1, "a batch file is a mapping (batch:, mission:, seeds:, ...)"))
    for key in doc:
        if key not in TOP_KEYS:
            ck.err(
                doc.key_loc(key), f"unknown key '{key}'", suggest(str(key), TOP_KEYS) or f"keys: {', '.join(TOP_KEYS)}"
            )
    name = doc.get("batch")
    if not isinstance(name, str) or not name.strip():
        ck.err(doc.loc_of("batch") if "batch" in doc else doc.loc, "needs 'batch: NAME' (a non-empty string)")
    base = path.resolve().parent
    missions = _missions(doc, base, ck)
    scenes = _scenes(doc, base, ck)
    seeds = _seeds(doc, ck)
    grid_set = _grid(doc, "set", ck)
    grid_world = _grid(doc, "world", ck)
    _check_world_keys(grid_world, doc, ck)
    time_limit = _positive(doc, "time_limit_s", ck)
    hang = _positive(doc, "hang_timeout_s", ck)
    keep = doc.get("keep_logs", "failures")
    if keep not in KEEP_LOGS:
        ck.err(doc.loc_of("keep_logs"), f"keep_logs must be one of {', '.join(KEEP_LOGS)}, got {keep!r}")
    expect = _expect(doc, ck)
    spec = BatchSpec(
        name if isinstance(name, str) else "",
        str(path),
        missions,
        scenes,
        seeds,
        grid_set,
        grid_world,
        time_limit,
        hang,
        keep if keep in KEEP_LOGS else "failures",
        expect,
    )
    if not ck.errors:
        n = len(missions) * len(scenes) * len(seeds)
        for values in list(grid_set.values()) + list(grid_world.values()):
            n *= len(values)
        if n > MAX_RUNS:
            ck.err(doc.loc, f"the batch expands to {n} runs, more than {MAX_RUNS}")
    if ck.errors:
        raise InputError(ck.errors)
    if check_missions:
        check_runs(spec, doc)
    return spec


def _missions(doc: YMap, base: Path, ck: _Checker) -> list[str]:
    if ("mission" in doc) == ("missions" in doc):
        ck.err(doc.loc, "needs exactly one of 'mission: FILE' or 'missions: [FILE, ...]'")
        return []
    raw: Any = [doc["mission"]] if "mission" in doc else doc["missions"]
    if "missions" in doc and (not isinstance(raw, YList) or not raw):
        ck.err(doc.loc_of("missions"), "'missions' must be a non-empty list of files")
        return []
    out = []
    for i, item in enumerate(raw):
        loc = doc.loc_of("mission") if "mission" in doc else raw.loc_of(i)
        if not isinstance(item, str) or not item.strip():
            ck.err(loc, f"a mission is a file name, got {item!r}")
            continue
        p = (base / item).resolve()
        if not p.is_file():
            ck.err(loc, f"no mission file '{item}' (relative to the batch file)")
            continue
        out.append(str(p))
    return out


def _scenes(doc: YMap, base: Path, ck: _Checker) -> list[str | None]:
    if "scenes" not in doc:
        return [None]
    raw = doc["scenes"]
    if not isinstance(raw, YList) or not raw:
        ck.err(doc.loc_of("scenes"), "'scenes' must be a non-empty list of scene names or files")
        return [None]
    out: list[str | None] = []
    for i, item in enumerate(raw):
        if not isinstance(item, str) or not item.strip():
            ck.err(raw.loc_of(i), f"a scene is a name or a file, got {item!r}")
        elif item.endswith((".yaml", ".yml")) or "/" in item:
            out.append(str((base / item).resolve()))
        else:
            out.append(item)
    return out


def _seeds(doc: YMap, ck: _Checker) -> list[int]:
    raw = doc.get("seeds", None)
    loc = doc.loc_of("seeds") if "seeds" in doc else doc.loc
    if raw is None:
        ck.err(loc, "needs 'seeds:' ('A..B' or a list of integers)")
        return []
    if isinstance(raw, str):
        m = _RANGE.match(raw)
        if not m or int(m.group(1)) > int(m.group(2)):
            ck.err(loc, f"seeds must be 'A..B' with A <= B (inclusive), got {raw!r}")
            return []
        lo, hi = int(m.group(1)), int(m.group(2))
        if hi - lo >= MAX_RUNS:
            ck.err(loc, f"seeds {raw!r}: more than {MAX_RUNS} seeds")
            return []
        return list(range(lo, hi + 1))
    if isinstance(raw, bool) or not isinstance(raw, (int, YList)):
        ck.err(loc, f"seeds must be 'A..B' or a list of integers, got {raw!r}")
        return []
    items = [raw] if isinstance(raw, int) else list(raw)
    bad = [i for i, s in enumerate(items) if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    for i in bad:
        ck.err(raw.loc_of(i) if isinstance(raw, YList) else loc, f"a seed is an integer >= 0, got {items[i]!r}")
    if not items:
        ck.err(loc, "seeds: the list is empty")
    if len(set(items)) != len(items):
        ck.err(loc, "seeds: a seed is listed twice")
    return [] if bad else items


def _grid(doc: YMap, key: str, ck: _Checker) -> dict[str, list[Any]]:
    if key not in doc:
        return {}
    raw = doc[key]
    if not isinstance(raw, YMap):
        ck.err(doc.loc_of(key), f"'{key}' must map each key to a list of values")
        return {}
    out = {}
    for k, values in raw.items():
        if not isinstance(values, YList) or not values:
            ck.err(
                raw.loc_of(k),
                f"{key} '{k}': expected a non-empty list of values, got {values!r}",
                f"write '{k}: [{json.dumps(values, default=str)}]' for one value",
            )
            continue
        out[str(k)] = [_plain(v) for v in values]
    return out


def _plain(v: Any) -> Any:
    """YMap/YList -> dict/list (hashable into the spec, JSON-able)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_plain(x) for x in v]
    return v


def _check_world_keys(grid: dict[str, list[Any]], doc: YMap, ck: _Checker) -> None:
    try:
        from ..sim import BACKEND_OPTIONS
    except ImportError:
        return
    known = set(BACKEND_OPTIONS) - {"gains"} | {"start"}
    raw = doc.get("world") if isinstance(doc.get("world"), YMap) else None
    for k, values in grid.items():
        loc = raw.key_loc(k) if raw is not None else doc.loc
        if k not in known:
            ck.err(loc, f"unknown world option '{k}'", suggest(k, known) or f"options: {', '.join(sorted(known))}")
        elif k == "start":
            for i, v in enumerate(values):
                if (
                    isinstance(v, dict)
                    and {"x", "y"} <= set(v) <= {"x", "y", "yaw"}
                    and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v.values())
                ):
                    values[i] = f"{v['x']:g},{v['y']:g},{v.get('yaw', 0.0):g}"  # as --start takes it
                elif not isinstance(v, str):
                    ck.err(loc, f"world start: a location name, 'random', 'x,y,yaw' or {{x, y, yaw}}, got {v!r}")
        elif k == "camera_size":
            for v in values:
                if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and x > 0 for x in v)):
                    ck.err(loc, f"world camera_size: [width, height] in pixels, got {v!r}")
        else:
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
                    ck.err(loc, f"world {k}: a number >= 0, got {v!r}")


def _positive(doc: YMap, key: str, ck: _Checker) -> float | None:
    if key not in doc:
        return None
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
        ck.err(doc.loc_of(key), f"{key} must be a number > 0 (seconds), got {v!r}")
        return None
    return float(v)


def _expect(doc: YMap, ck: _Checker) -> dict[str, Any]:
    if "expect" not in doc:
        return {}
    raw = doc["expect"]
    if not isinstance(raw, YMap):
        ck.err(doc.loc_of("expect"), "'expect' must be a mapping (delivered, arrived, ...)")
        return {}
    for k in raw:
        if k not in EXPECT_KEYS:
            ck.err(
                raw.key_loc(k),
                f"unknown expect key '{k}'",
                suggest(str(k), EXPECT_KEYS) or f"keys: {', '.join(EXPECT_KEYS)}",
            )
    delivered = raw.get("delivered", YList())
    if not isinstance(delivered, YList):
        ck.err(raw.loc_of("delivered"), "expect delivered: a list of {parcel: ID, table: NAME}")
    else:
        for i, d in enumerate(delivered):
            if not (isinstance(d, dict) and set(d) == {"parcel", "table"}):
                ck.err(delivered.loc_of(i), f"expect delivered: each item is {{parcel: ID, table: NAME}}, got {d!r}")
    if "arrived" in raw and not isinstance(raw["arrived"], str):
        ck.err(raw.loc_of("arrived"), "expect arrived: a location name or ${key}")
    for k in ("arrive_tol_m", "arrive_tol_deg", "min_clearance_m"):
        v = raw.get(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0):
            ck.err(raw.loc_of(k), f"expect {k}: a number >= 0, got {v!r}")
    return _plain(raw)


def resolve_refs(value: Any, blackboard: dict[str, Any]) -> Any:
    """``${key}`` in an ``expect`` value from the run's blackboard."""
    if isinstance(value, str):
        m = REF_PATTERN.fullmatch(value)
        if m:
            return blackboard.get(m.group(1))
        return REF_PATTERN.sub(lambda mm: str(blackboard.get(mm.group(1))), value)
    if isinstance(value, dict):
        return {k: resolve_refs(v, blackboard) for k, v in value.items()}
    if isinstance(value, list):
        return [resolve_refs(v, blackboard) for v in value]
    return value


def check_runs(spec: BatchSpec, doc: YMap | None = None) -> None:
    """Validate every mission in every scene with every ``set`` value and
    every start, as the runs will (``prepare``); raise one
    :class:`InputError` with every problem, before anything runs."""
    from ..launch import prepare
    from ..mission import load_mission

    errors: list[Diagnostic] = []
    set_loc = doc.loc_of("set") if doc is not None and "set" in doc else Loc(1, 1)
    for mission_path in spec.missions:
        try:
            bb = load_mission(mission_path).blackboard
        except InputError as exc:
            errors += exc.diagnostics
            continue
        for k in spec.grid_set:
            if k not in bb:
                loc = doc["set"].key_loc(k) if doc is not None and "set" in doc else set_loc
                errors.append(
                    Diagnostic(
                        spec.path,
                        loc.line,
                        loc.col,
                        f"set '{k}' is not a blackboard key of {Path(mission_path).name}",
                        suggest(k, bb),
                    )
                )
    if errors:
        raise InputError(errors)
    starts = spec.grid_world.get("start", [None])
    world = doc.get("world") if doc is not None and isinstance(doc.get("world"), YMap) else None
    start_loc = world.key_loc("start") if world is not None else Loc(1, 1)
    for mission_path, scene in itertools.product(spec.missions, spec.scenes):
        for values in itertools.product(*spec.grid_set.values()):
            for start in starts:
                try:
                    prepare(mission_path, overrides=dict(zip(spec.grid_set, values)) or None, scene=scene, start=start)
                except InputError as exc:
                    for d in exc.diagnostics:
                        if d.path == "--start":  # the start came from this batch file
                            d = Diagnostic(
                                spec.path,
                                start_loc.line,
                                start_loc.col,
                                f"world start: {d.message} in {Path(mission_path).name}",
                                d.hint,
                            )
                        if d not in errors:
                            errors.append(d)
                except ImportError:
                    return
    if errors:
        raise InputError(errors)


def batch_schema() -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of the batch file, for editors."""
    grid = {"type": "object", "additionalProperties": {"type": "array", "minItems": 1}}
    number = {"type": "number", "exclusiveMinimum": 0}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "Reparto batch",
        "type": "object",
        "required": ["batch", "seeds"],
        "oneOf": [{"required": ["mission"]}, {"required": ["missions"]}],
        "additionalProperties": False,
        "properties": {
            "batch": {"type": "string", "minLength": 1, "description": TOP_KEYS["batch"]},
            "description": {"type": "string"},
            "mission": {"type": "string", "description": TOP_KEYS["mission"]},
            "missions": {
                "type": "array",
                "items": {"type": "string"},
                "minItems": 1,
                "description": TOP_KEYS["missions"],
            },
            "scenes": {"type": "array", "items": {"type": "string"}, "minItems": 1, "description": TOP_KEYS["scenes"]},
            "seeds": {
                "description": TOP_KEYS["seeds"],
                "oneOf": [
                    {"type": "string", "pattern": r"^\s*-?\d+\s*\.\.\s*-?\d+\s*$"},
                    {"type": "array", "items": {"type": "integer", "minimum": 0}, "minItems": 1},
                ],
            },
            "set": grid | {"description": TOP_KEYS["set"]},
            "world": grid | {"description": TOP_KEYS["world"]},
            "time_limit_s": number | {"description": TOP_KEYS["time_limit_s"]},
            "hang_timeout_s": number | {"description": TOP_KEYS["hang_timeout_s"]},
            "keep_logs": {"enum": list(KEEP_LOGS), "description": TOP_KEYS["keep_logs"]},
            "expect": {
                "type": "object",
                "additionalProperties": False,
                "description": TOP_KEYS["expect"],
                "properties": {
                    "delivered": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "required": ["parcel", "table"],
                            "additionalProperties": False,
                            "properties": {"parcel": {"type": ["integer", "string"]}, "table": {"type": "string"}},
                        },
                    },
                    "arrived": {"type": "string"},
                    "arrive_tol_m": {"type": "number", "minimum": 0},
                    "arrive_tol_deg": {"type": "number", "minimum": 0},
                    "min_clearance_m": {"type": "number", "minimum": 0},
                },
            },
        },
    }
