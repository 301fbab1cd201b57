"""The skill API: what a plugin author writes.

A skill is a py_trees behaviour with a declared interface, in the spirit of
BehaviorTree.CPP's ports and Nav2's plugin parameters::

    class Wave(Skill):
        '''Wave the arm a few times.'''
        name = "wave"
        params = {"times": Param(int, default=3, min=1, max=10, doc="how often")}
        writes = {"waved": Port(int, "how many waves were done")}

        def on_start(self):
            self.done = 0

        def on_tick(self):
            self.done += 1
            self.bb_set("waved", self.done)
            return Status.SUCCESS if self.done >= self.p.times else Status.RUNNING

and registers with one line in its distribution's ``pyproject.toml``::

    [project.entry-points."reparto.skills"]
    wave = "my_package.wave:Wave"

A skill declares the codes it fails with, ``failures = {"lost": "the
estimate is not localized"}``, and fails with ``return self.fail("lost",
detail)``; the code is written to its ``failure_reason`` output port (a
mission may map it elsewhere with ``ports:``), so a ``check`` in a
``selector`` can branch on it. ``fail`` with an undeclared code raises: the
validator and the docs trust the declaration.

Lifecycle (py_trees' own, renamed so the base class can do the book-keeping
around it): ``setup`` once when the tree is built; ``on_start`` when the node
goes from not-running to running (``initialise``; ``${...}`` parameters are
resolved from the blackboard just before); ``on_tick`` every tick while
running (``update``); ``on_stop(status)`` when it finishes or is preempted
(``terminate``). An exception in any of them turns the node into FAILURE
with the error as its feedback instead of crashing the mission; one in
``setup_skill`` makes every start of the node FAILURE (``exception in
setup_skill: ...``). ``SystemExit`` and ``KeyboardInterrupt`` are not
caught: the runner ends the run there, as ERROR and INTERRUPTED, and says
so in the outcome and the log.

A skill receives the :class:`~reparto.framework.world.World` and the
blackboard, nothing else: no ground truth, no file formats, no log.
"""

from __future__ import annotations

import math
import re
import traceback
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
import py_trees
from py_trees.common import Access, Status

from .kinds import KINDS
from .world import World
from .yamlsrc import number_hint

__all__ = [
    "Skill",
    "Param",
    "Port",
    "POSE_FIELDS",
    "FAILURE_PORT",
    "FRAMEWORK_FAILURES",
    "UndeclaredFailure",
    "Status",
    "REQUIRED",
    "resolve_references",
    "find_references",
    "malformed_references",
    "REF_PATTERN",
    "KEY_PATTERN",
]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()
"""Default marker of a parameter the mission must give."""

REF_PATTERN = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_./]*)\}")
"""``${name}``: a blackboard value read when the node starts."""

KEY_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
"""A blackboard key a node's ``ports:`` may map a port to."""

_TYPE_NAMES = {int: "integer", float: "number", str: "string", bool: "boolean", list: "list", dict: "mapping"}


@dataclass(frozen=True)
class Param:
    """A typed skill parameter with its default, range and documentation.

    ``type`` is one of int, float, str, bool, list, dict, or a tuple of them
    (a float parameter also accepts an integer). ``min``/``max`` bound
    numbers; ``choices`` restricts to a set of values. A list may declare
    ``items`` (a Param every element must pass) and ``length`` (exact); a
    mapping may declare ``fields`` (name -> Param: no other keys, the
    required ones present), e.g. a pose ``{x, y, yaw}``.
    """

    type: type | tuple
    default: Any = REQUIRED
    doc: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple | None = None
    unit: str = ""
    refers: str | None = None
    """What a string value names in the scene, checked by the validator:
    ``location`` (a named pose), ``table`` or ``marker`` (a marker id)."""
    items: Param | None = None
    length: int | None = None
    fields: dict[str, Param] | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def types(self) -> tuple:
        return self.type if isinstance(self.type, tuple) else (self.type,)

    def type_name(self) -> str:
        return " or ".join(_TYPE_NAMES.get(t, t.__name__) for t in self.types)

    def check(self, value: Any) -> str | None:
        """Return why ``value`` is invalid for this parameter, or None (a
        tuple passes for a list, as Python callers write them)."""
        types = self.types
        if list in types and isinstance(value, tuple):
            value = list(value)
        ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
        if not ok and float in types and isinstance(value, int) and not isinstance(value, bool):
            ok = True
        if not ok:
            got = f"expected {self.type_name()}, got {_TYPE_NAMES.get(type(value), type(value).__name__)} {value!r}"
            hint = number_hint(value) if (int in types or float in types) else None
            return got + (f" ({hint})" if hint else "")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if isinstance(value, float) and not math.isfinite(value):
                return f"must be finite, got {value!r}"
            if self.min is not None and value < self.min:
                return f"must be >= {self.min}, got {value!r}"
            if self.max is not None and value > self.max:
                return f"must be <= {self.max}, got {value!r}"
        if self.choices is not None and value not in self.choices:
            return f"must be one of {', '.join(map(repr, self.choices))}, got {value!r}"
        if isinstance(value, list):
            return self._check_items(value)
        if isinstance(value, dict) and self.fields is not None:
            return self._check_fields(value)
        return None

    def _check_items(self, value: list) -> str | None:
        if self.length is not None and len(value) != self.length:
            return f"expected a list of {self.length} values, got {len(value)}"
        if self.items is not None:
            for i, item in enumerate(value):
                problem = self.items.check(item)
                if problem:
                    return f"item {i}: {problem}"
        return None

    def _check_fields(self, value: dict) -> str | None:
        fields = self.fields or {}
        names = ", ".join(k + ("" if p.required else "?") for k, p in fields.items())
        for key, item in value.items():
            if key not in fields:
                return f"unknown field '{key}' (expected {{{names}}})"
            problem = fields[key].check(item)
            if problem:
                return f"field '{key}': {problem}"
        for key, p in fields.items():
            if p.required and key not in value:
                return f"missing field '{key}' (expected {{{names}}})"
        return None

    def coerce(self, value: Any) -> Any:
        """Convert an accepted value to the declared type (int -> float)."""
        if float in self.types and int not in self.types and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, list) and self.items is not None:
            return [self.items.coerce(v) for v in value]
        if isinstance(value, dict) and self.fields is not None:
            return {k: self.fields[k].coerce(v) if k in self.fields else v for k, v in value.items()}
        return value


POSE_FIELDS = {"x": Param(float, unit="m"), "y": Param(float, unit="m"), "yaw": Param(float, 0.0, unit="rad")}
"""The fields of a planar pose written as a mapping, ``{x, y, yaw}``."""


@dataclass(frozen=True)
class Port:
    """A blackboard key a skill reads or writes, with its type and meaning.

    ``kind`` says what the value is for the framework's consumers (one of
    :data:`~reparto.framework.kinds.KINDS`: ``route``, ``pose_estimate``,
    ``particles``, ``recorded_obstacles``, ``localized``), so the log and the viewer
    find it under whatever key the mission maps the port to; it matters on
    a port the skill writes."""

    type: type | tuple | None = None
    doc: str = ""
    optional: bool = False
    kind: str | None = None

    def __post_init__(self) -> None:
        if self.kind is not None and self.kind not in KINDS:
            raise ValueError(f"unknown port kind {self.kind!r} (known: {', '.join(KINDS)})")


FAILURE_PORT = "failure_reason"
"""The output port every skill writes its outcome to when it finishes:
its failure code after FAILURE, None after SUCCESS (as Nav2's action nodes
set ``error_code_id``, NONE on success); untouched while it runs and when
it is preempted. A mission maps it (``ports: {failure_reason: plan_error}``)
so that a ``check`` in a ``selector`` can branch on why a node failed."""

FRAMEWORK_FAILURES = {
    "exception": "the skill's code raised (the traceback is in the log)",
    "bad_parameter": "a ${...} parameter's blackboard value broke its declaration when the node started",
    "unspecified": "the skill returned FAILURE without a code (not self.fail(code))",
}
"""Failure codes the base class gives every skill, on top of its own."""


class UndeclaredFailure(ValueError):
    """A skill called ``self.fail(code)`` with a code its class does not
    declare in ``failures``: a bug in the skill, reported as ``exception``."""


def resolve_references(value: Any, lookup) -> Any:
    """Replace ``${name}`` in ``value`` (recursively) using ``lookup(name)``.

    A string that is exactly one reference takes the referenced value with
    its type; a reference inside a longer string is formatted into it.
    """
    if isinstance(value, str):
        match = REF_PATTERN.fullmatch(value)
        if match:
            return lookup(match.group(1))
        return REF_PATTERN.sub(lambda m: str(lookup(m.group(1))), value)
    if isinstance(value, list):
        return [resolve_references(v, lookup) for v in value]
    if isinstance(value, dict):
        return {k: resolve_references(v, lookup) for k, v in value.items()}
    return value


def find_references(value: Any) -> set[str]:
    """All ``${name}`` names used anywhere in ``value``."""
    if isinstance(value, str):
        return set(REF_PATTERN.findall(value))
    if isinstance(value, (list, tuple)):
        return set().union(*map(find_references, value)) if value else set()
    if isinstance(value, dict):
        return set().union(*map(find_references, value.values())) if value else set()
    return set()


def malformed_references(value: Any) -> list[str]:
    """Every ``${...}`` in ``value``'s strings that is not a reference
    (``${}``, ``${1abc}``, an unclosed ``${a``), which would otherwise stay
    literal text silently."""
    if isinstance(value, str):
        rest = REF_PATTERN.sub("", value)
        return [m.group(0) for m in _DOLLAR_BRACE.finditer(rest)]
    if isinstance(value, (list, tuple)):
        return [bad for v in value for bad in malformed_references(v)]
    if isinstance(value, dict):
        return [bad for v in value.values() for bad in malformed_references(v)]
    return []


_DOLLAR_BRACE = re.compile(r"\$\{[^}]*\}?")


_FAILURE_PORT_DECL = Port(
    str, "failure code after FAILURE (one of the skill's failures), None after SUCCESS", optional=True
)


class Skill(py_trees.behaviour.Behaviour):
    """Base class of every skill. Subclasses set the class attributes and
    override ``on_start`` / ``on_tick`` / ``on_stop`` (and ``setup_skill``)."""

    name: ClassVar[str] = ""  # type: ignore[misc]  # the class's name; py_trees' instance name is the node's
    """Registered name, used as the node key in missions (``pick: {...}``)."""
    params: ClassVar[dict[str, Param]] = {}
    reads: ClassVar[dict[str, Port]] = {}
    writes: ClassVar[dict[str, Port]] = {}
    failures: ClassVar[dict[str, str]] = {}
    """The codes this skill fails with, code -> when (``{"lost": "the
    estimate is not localized"}``): the contract a mission branches on,
    like Nav2's error codes. ``self.fail`` refuses any other code; the
    :data:`FRAMEWORK_FAILURES` come on top."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if FAILURE_PORT not in cls.writes:  # every skill has the failure port, declared once here
            cls.writes = {**cls.writes, FAILURE_PORT: _FAILURE_PORT_DECL}

    @classmethod
    def failure_codes(cls) -> dict[str, str]:
        """Every code a node of this skill may fail with: its own, then the framework's."""
        return {**cls.failures, **FRAMEWORK_FAILURES}

    def __init__(
        self, node_name: str, world: World | None, params: dict[str, Any], ports: dict[str, str] | None = None
    ):
        self.skill_name = type(self).name
        super().__init__(name=node_name)
        self.world = world
        self._raw_params = dict(params)
        self.p = SimpleNamespace()
        self.failure_reason: str | None = None
        self._setup_error: str | None = None
        """Set when ``setup_skill`` raised: every start of the node then fails."""
        self._error: str | None = None
        self.bb = self.attach_blackboard_client(name=node_name)
        self.ports: dict[str, str] = {}
        """Port name -> the blackboard key it is stored under (the
        mission's ``ports:``; a port not named there is its own key)."""
        self.bind_ports(ports or {})
        for ref in sorted(find_references(self._raw_params) - set(self.reads) - set(self.writes)):
            self.bb.register_key(key=ref, access=Access.READ)
        self.messages: list[tuple[str, str]] = []
        self.rng = np.random.default_rng(0)
        """This node's random generator, seeded by the builder from the
        mission seed and the node id: use it for all randomness."""
        self.services: dict = {}
        """Shared with every skill of the mission by the builder (the runner
        calls each service once before every tick)."""

    def bind_ports(self, ports: dict[str, str]) -> None:
        """Store each declared port under the key ``ports`` maps it to
        (py_trees' ``remap_to``): the skill goes on reading and writing its
        port names, the blackboard holds them where the mission said."""
        unknown = set(ports) - set(self.reads) - set(self.writes)
        if unknown:
            raise ValueError(f"skill '{self.skill_name}' has no port {', '.join(map(repr, sorted(unknown)))}")
        for key in list(self.ports):
            self.bb.unregister_key(key, clear=False)
        self.ports = {port: ports.get(port, port) for port in {**self.reads, **self.writes}}
        for port in self.reads:
            self.bb.register_key(key=port, access=Access.READ, remap_to="/" + self.ports[port])
        for port in self.writes:
            self.bb.register_key(key=port, access=Access.WRITE, remap_to="/" + self.ports[port])

    # --- hooks for subclasses -------------------------------------------
    def setup_skill(self) -> None:
        """Once, after the tree is built (load models, warm caches)."""

    def on_start(self) -> None:
        """The node starts running; ``self.p`` holds resolved parameters."""

    def on_tick(self) -> Status:
        """One tick; return RUNNING, SUCCESS or FAILURE."""
        raise NotImplementedError

    def on_stop(self, new_status: Status) -> None:
        """The node finished (SUCCESS/FAILURE) or was preempted (INVALID)."""

    # --- helpers ----------------------------------------------------------
    def fail(self, reason: str, detail: str = "") -> Status:
        """Return FAILURE with a machine-readable ``reason`` (``no_path``),
        one of the class's declared :attr:`failures`; an undeclared one
        raises :class:`UndeclaredFailure` (the node fails ``exception``)."""
        if reason not in self.failure_codes():
            declared = ", ".join(sorted(self.failures)) or "none"
            raise UndeclaredFailure(
                f"skill '{self.skill_name}' failed with undeclared code {reason!r} (it declares: {declared})"
            )
        self.failure_reason = reason
        self.feedback_message = f"{reason}: {detail}" if detail else reason
        return Status.FAILURE

    def bb_get(self, key: str, default: Any = None) -> Any:
        try:
            return self.bb.get(key)
        except KeyError:
            return default

    def bb_set(self, key: str, value: Any) -> None:
        self.bb.set(key, value, overwrite=True)

    def start_service(self, service_name: str, callback) -> None:
        """Keep ``callback()`` running once before every tree tick for the
        rest of the mission, after this node has finished (e.g. a pose
        estimator that goes on tracking once localization converged).
        Starting a service under an existing name replaces it."""
        self.services[service_name] = callback

    def stop_service(self, service_name: str) -> None:
        self.services.pop(service_name, None)

    def log(self, text: str, level: str = "INFO") -> None:
        """A message for the mission log (``/log``)."""
        self.messages.append((level, text))

    # --- py_trees lifecycle, guarded --------------------------------------
    def setup(self, **kwargs) -> None:
        self._setup_error = None
        try:
            self.setup_skill()
        except Exception as exc:  # noqa: BLE001 - the node fails when it starts, the mission carries on
            self._record_error("setup_skill", exc)
            self._setup_error = self._error

    def initialise(self) -> None:
        self.failure_reason = None
        self.feedback_message = ""
        self._error = None
        if self._setup_error is not None:  # every start fails: setup never completed
            self._error = self._setup_error
            self.failure_reason = "exception"
            self.feedback_message = f"exception in setup_skill: {self._setup_error}"
            return
        try:
            self.p = self.resolve_params()
        except ValueError as exc:
            self.fail("bad_parameter", str(exc))
            self._error = str(exc)
            return
        except Exception as exc:  # noqa: BLE001
            self._record_error("resolving parameters", exc)
            return
        try:
            self.on_start()
        except Exception as exc:  # noqa: BLE001 - a skill bug must not kill the mission
            self._record_error("on_start", exc)

    @classmethod
    def preload(cls) -> None:
        """Import what this skill's ticks need (compiled kernels, models).

        Called once before a run (:func:`reparto.framework.launch.prepare`),
        never by validation or tree tests: a skill that imports its heavy
        modules where it uses them overrides this, so ``reparto validate``
        does not load them and a run does not pay them in its first tick.
        The default does nothing."""

    def resolve_params(self) -> SimpleNamespace:
        """Declared defaults, overridden by the node's parameters with
        ``${...}`` read from the blackboard now; values that came from the
        blackboard are checked against their declaration again (the
        validator could only check the static ones)."""
        values = {k: prm.default for k, prm in self.params.items() if not prm.required}
        for key, raw in self._raw_params.items():
            value = resolve_references(raw, self._lookup)
            prm = self.params.get(key)
            if prm is not None and value is not raw:
                problem = prm.check(value)
                if problem:
                    raise ValueError(f"parameter '{key}' = {raw!r}: {problem}")
            values[key] = value
        return SimpleNamespace(**{k: self.params[k].coerce(v) if k in self.params else v for k, v in values.items()})

    def update(self) -> Status:
        """``on_tick``, guarded; a RUNNING tick (the common one) returns at
        once, a finished one writes the failure port."""
        status = self._update()
        if status is Status.RUNNING:
            return status
        if status is Status.FAILURE:
            self.failure_reason = self.failure_reason or "unspecified"
            self.bb_set(FAILURE_PORT, self.failure_reason)
        elif status is Status.SUCCESS:
            self.bb_set(FAILURE_PORT, None)
        return status

    def _update(self) -> Status:
        if self._error is not None:
            return Status.FAILURE
        try:
            status = self.on_tick()
        except Exception as exc:  # noqa: BLE001
            self._record_error("on_tick", exc)
            return Status.FAILURE
        if not isinstance(status, Status):
            self._record_error("on_tick", TypeError(f"returned {status!r}, not a py_trees Status"))
            return Status.FAILURE
        return status

    def terminate(self, new_status: Status) -> None:
        try:
            self.on_stop(new_status)
        except Exception as exc:  # noqa: BLE001
            self._record_error("on_stop", exc)

    def _lookup(self, key: str) -> Any:
        return self.bb.get(key)

    def _record_error(self, where: str, exc: BaseException) -> None:
        self._error = f"{type(exc).__name__}: {exc}"
        self.failure_reason = "exception"
        self.feedback_message = f"exception in {where}: {self._error}"
        self.messages.append(("ERROR", f"{self.feedback_message}\n{traceback.format_exc(limit=6)}"))
