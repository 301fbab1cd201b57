"""The runner: tick the tree at a fixed rate of mission time.

One loop iteration is one tick::

    services (estimators started by skills) -> tree tick -> record -> step world

The world advances by exactly ``1 / tick_hz`` seconds between ticks, so a run
depends only on the mission, its parameters and the seed. The loop stops when
the root succeeds or fails, at the mission time limit, on SIGINT/SIGTERM, or
when an observer fails; in every case running skills are stopped, the world
is closed and every observer is closed (the log recorder finalizes the log).
Whoever watches the run (recorder, progress, live viewer) is a
:class:`~reparto.framework.observer.TickObserver`.
"""

from __future__ import annotations

import operator
import signal
import time
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import Status

from .behaviours import MissionClock
from .builder import BuiltTree, SkillFactory, build
from .errors import LogWriteError
from .mission import DEFAULT_TICK_HZ, DEFAULT_TIME_LIMIT_S, Mission
from .observer import ObserverError, TickObserver
from .registry import Registry, installed
from .skill import Skill
from .ticks import LogMessage, NodeTick, TickRecord
from .world import WorldBackend

_new_tuple = tuple.__new__
_first = operator.itemgetter(0)

EXIT_CODES = {"SUCCESS": 0, "FAILURE": 1, "TIMEOUT": 1, "INTERRUPTED": 1, "ERROR": 3}


@dataclass
class Outcome:
    """How a run ended."""

    status: str
    """SUCCESS, FAILURE, TIMEOUT (mission time limit), INTERRUPTED (signal), ERROR."""
    reason: str = ""
    ticks: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    failure_chain: list[dict[str, Any]] = field(default_factory=list)
    """Root to failing leaf: ``{"id", "name", "kind", "feedback"}`` each."""

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.status]

    def as_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "reason": self.reason,
            "ticks": self.ticks,
            "sim_time_s": round(self.sim_time_s, 6),
            "wall_time_s": round(self.wall_time_s, 3),
            "failure_chain": self.failure_chain,
        }


class Runner:
    """Runs one mission once. ``backend`` may be None for tree-only runs
    (mocked skills, no robot). ``observers`` watch the run, in this order
    (see :mod:`~reparto.framework.observer` for the calls and what a failing
    observer does to the outcome). ``realtime``: pace mission time to the
    wall clock (True), or to a multiple of it (a number: 2.0 runs at twice
    real time); False runs as fast as it can."""

    def __init__(
        self,
        mission: Mission,
        registry: Registry | None = None,
        backend: WorldBackend | None = None,
        *,
        seed: int = 0,
        tick_hz: float | None = None,
        time_limit_s: float | None = None,
        observers: Sequence[TickObserver] = (),
        skill_factory: SkillFactory | None = None,
        realtime: bool | float = False,
    ):
        self.mission = mission
        self.registry = registry or installed()
        self.backend = backend
        self.seed = seed
        self.tick_hz = tick_hz or mission.run.get("tick_hz", DEFAULT_TICK_HZ)
        self.time_limit_s = time_limit_s or mission.run.get("time_limit_s", DEFAULT_TIME_LIMIT_S)
        self.observers = list(observers)
        self.skill_factory = skill_factory
        self.realtime = realtime
        self.tree: BuiltTree | None = None
        self.clock = MissionClock(1.0 / self.tick_hz)
        self._stop_reason: str | None = None
        self._observing = False
        self._hard_stop: KeyboardInterrupt | None = None

    # --- clock ------------------------------------------------------------
    @property
    def dt_s(self) -> float:
        return 1.0 / self.tick_hz

    @property
    def tick(self) -> int:
        """Ticks done so far (the tree's clock, :class:`MissionClock`)."""
        return self.clock.tick

    @tick.setter
    def tick(self, value: int) -> None:
        self.clock.tick = value

    def now_s(self) -> float:
        """Mission time: tick count times the tick period (exact, no drift)."""
        return self.clock()

    def request_stop(self, reason: str = "interrupted") -> None:
        """Ask the loop to stop after the current tick (signal-safe)."""
        self._stop_reason = reason

    # --- the loop -----------------------------------------------------------
    def run(self, handle_signals: bool = False) -> Outcome:
        wall0 = time.perf_counter()
        outcome = Outcome("ERROR", "did not start")
        py_trees.blackboard.Blackboard.clear()
        try:
            with _signals(self) if handle_signals else _nothing():
                outcome = self._run()
        except ObserverError as exc:  # the run is an error, reported as its outcome
            outcome = Outcome("ERROR", _reason(exc), self.tick + (exc.stage == "on_tick"), self.now_s())
            self._shutdown_tree()
        except (KeyboardInterrupt, SystemExit) as exc:  # a second signal ended a stuck tick, or a skill raised it
            outcome = _abort_outcome(exc, self.tick, self.now_s())
            self._shutdown_tree()
        except Exception as exc:  # noqa: BLE001 - reported as exit 3, the log is still closed
            outcome = Outcome("ERROR", f"{type(exc).__name__}: {exc}", self.tick, self.now_s())
            self._shutdown_tree()
            raise
        finally:
            outcome.wall_time_s = time.perf_counter() - wall0
            self._close(outcome)
        return outcome

    def _run(self) -> Outcome:
        tree = self._start()
        observers = self.observers
        storage = py_trees.blackboard.Blackboard.storage
        blackboard = _BlackboardView(storage)
        last_values: dict[str, Any] = {}
        running: set[int] = set()
        telemetry = getattr(self.backend, "telemetry", None)
        if not any(getattr(o, "needs_telemetry", True) for o in observers):
            telemetry = None
        services, root, skills, clock = tree.services, tree.root, tree.skills, self.clock
        step = self.backend.step if self.backend is not None else None
        dt_s, realtime = self.dt_s, self.realtime
        last_tick = int(self.time_limit_s * self.tick_hz + 1e-6)
        wall_start = time.perf_counter()
        while True:
            if services:
                for service in list(services.values()):
                    service()
            visited = list(root.tick())
            if observers:
                record = self._record(tree, visited, running, storage, last_values)
                running = {b.reparto_id for b in visited if b.status is Status.RUNNING}  # type: ignore[attr-defined]
                self._notify(record, telemetry() if telemetry else None, blackboard)
            else:  # nobody reads the skills' messages
                for skill in skills:
                    if skill.messages:
                        skill.messages.clear()
            ended = self._ended(tree, last_tick)
            if ended is not None:
                return ended
            if step is not None:
                step(dt_s)
            clock.tick += 1
            if realtime:
                ahead = clock() / float(realtime) - (time.perf_counter() - wall_start)
                if ahead > 0:
                    time.sleep(ahead)

    def _start(self) -> BuiltTree:
        """The mission's blackboard written, the tree built and set up, and
        the observers told its structure."""
        writer = py_trees.blackboard.Client(name="mission")
        for key, value in self.mission.blackboard.items():
            writer.register_key(key=key, access=py_trees.common.Access.WRITE)
            writer.set(key, value)
        world = self.backend.world if self.backend is not None else None
        self.tree = tree = build(self.mission, self.registry, world, self.clock, self.seed, self.skill_factory)
        tree.root.setup_with_descendants()
        for observer in self.observers:
            try:
                observer.on_structure(tree.nodes, 0.0)
            except Exception as exc:  # noqa: BLE001 - ends the run as ERROR
                raise ObserverError(observer, "on_structure", exc) from exc
        return tree

    def _notify(self, record: TickRecord, sensed: Any, blackboard: Any) -> None:
        """Every observer's ``on_tick``; a second signal waits for them (a
        log record is never cut) and is raised after."""
        self._observing = True
        for observer in self.observers:
            try:
                observer.on_tick(record, sensed, blackboard)
            except Exception as exc:  # noqa: BLE001 - ends the run as ERROR
                raise ObserverError(observer, "on_tick", exc) from exc
        self._observing = False
        if self._hard_stop is not None:
            raise self._hard_stop

    def _ended(self, tree: BuiltTree, last_tick: int) -> Outcome | None:
        """The outcome when this tick ends the run: the root done, a stop
        asked for, or the time limit reached."""
        status = tree.root.status
        if status is Status.SUCCESS or status is Status.FAILURE:
            return self._finish(tree, status.value)
        if self._stop_reason is not None:
            return self._finish(tree, "INTERRUPTED", self._stop_reason)
        if self.tick >= last_tick:
            return self._finish(tree, "TIMEOUT", f"mission time limit of {self.time_limit_s:g} s reached")
        return None

    def _record(
        self, tree: BuiltTree, visited: list, running_before: set[int], storage: dict, last_values: dict
    ) -> TickRecord:
        """The tick's visited nodes in the order they finished their tick,
        then the nodes preempted this tick (running before, not visited)."""
        new = _new_tuple  # NodeTick's own __new__ is a Python call a node
        nodes = [new(NodeTick, (b.reparto_id, b.status._value_, b.feedback_message)) for b in visited]
        if running_before:
            for i in sorted(running_before.difference(map(_first, nodes))):
                b = tree.behaviours[i]
                nodes.append(new(NodeTick, (i, b.status._value_, b.feedback_message)))
        writes = {}
        for key, value in storage.items():
            if last_values.get(key, _MISSING) is not value:  # a write binds a new object
                writes[key[1:]] = value
                last_values[key] = value
        messages = []
        for skill in tree.skills:
            if skill.messages:
                messages += [LogMessage(level, skill.name, text) for level, text in skill.messages]
                skill.messages.clear()
        return TickRecord(self.tick, self.now_s(), tree.root.status._value_, tuple(nodes), writes, tuple(messages))

    def _finish(self, tree: BuiltTree, status: str, reason: str = "") -> Outcome:
        chain = failure_chain(tree) if status == "FAILURE" else []
        if status == "FAILURE" and chain:
            reason = chain[-1]["feedback"] or f"{chain[-1]['name']} failed"
        if status != "SUCCESS":
            self._shutdown_tree()
        return Outcome(status, reason, self.tick + 1, self.now_s(), failure_chain=chain)

    def _shutdown_tree(self) -> None:
        if self.tree is not None and self.tree.root.status == Status.RUNNING:
            self.tree.root.stop(Status.INVALID)

    def _close(self, outcome: Outcome) -> None:
        """Close the world, then every observer (each even if another fails);
        an observer that fails to close makes the outcome ERROR."""
        try:
            if self.backend is not None:
                self.backend.close()
        finally:
            failure = None
            for observer in self.observers:
                try:
                    observer.on_close(outcome)
                except Exception as exc:  # noqa: BLE001 - reported as the outcome
                    failure = failure or ObserverError(observer, "on_close", exc)
            if failure is not None and outcome.status != "ERROR":
                reason = _reason(failure)
                if isinstance(failure.exc, LogWriteError):
                    reason += f" (the mission ended {outcome.status})"
                outcome.status, outcome.reason, outcome.failure_chain = "ERROR", reason, []


def _reason(failure: ObserverError) -> str:
    """An observer's failure as an outcome's reason; a log that cannot be
    written already says it in one line (``log: no space left on device writing PATH``)."""
    return str(failure.exc) if isinstance(failure.exc, LogWriteError) else str(failure)


def failure_chain(tree: BuiltTree) -> list[dict[str, Any]]:
    """Follow FAILURE from the root down to the leaf that caused it."""
    chain: list[dict[str, Any]] = []
    node: py_trees.behaviour.Behaviour | None = tree.root
    while node is not None and node.status == Status.FAILURE:
        info = tree.nodes[tree.ids[node.id]]
        entry = {"id": info.id, "name": info.name, "kind": info.kind, "feedback": node.feedback_message}
        if isinstance(node, Skill) and node.failure_reason:
            entry["reason"] = node.failure_reason
        chain.append(entry)
        failed = [c for c in node.children if c.status == Status.FAILURE]
        node = failed[-1] if failed else None
    return chain


class _Missing:
    pass


_MISSING = _Missing()


class _BlackboardView:
    """Read-only view of the blackboard storage without leading slashes."""

    def __init__(self, storage: dict):
        self._storage = storage

    def get(self, key: str, default: Any = None) -> Any:
        return self._storage.get("/" + key, default)

    def __getitem__(self, key: str) -> Any:
        return self._storage["/" + key]

    def __contains__(self, key: str) -> bool:
        return "/" + key in self._storage

    def keys(self):
        return [k.lstrip("/") for k in self._storage]

    def items(self):
        return [(k.lstrip("/"), v) for k, v in self._storage.items()]


@contextmanager
def _nothing():
    yield


class SecondSignal(KeyboardInterrupt):
    """A second SIGINT/SIGTERM while a tick has not ended (a skill's
    ``on_tick`` that never returns): the runner ends the run at once, as
    INTERRUPTED, and still stops the skills, closes the world and the log."""


def _abort_outcome(exc: BaseException, tick: int, t_s: float) -> Outcome:
    """The outcome of a run that a signal or a skill's SystemExit /
    KeyboardInterrupt ended in the middle of tick ``tick``."""
    where = f"in tick {tick}" + (f" (in skill '{name}')" if (name := _raising_skill(exc)) else "")
    if isinstance(exc, SecondSignal):
        return Outcome("INTERRUPTED", f"{exc.args[0]} {where}", tick, t_s)
    if isinstance(exc, KeyboardInterrupt):
        return Outcome("INTERRUPTED", f"KeyboardInterrupt {where}", tick, t_s)
    return Outcome("ERROR", f"SystemExit({getattr(exc, 'code', None)!r}) raised {where}", tick, t_s)


def _raising_skill(exc: BaseException) -> str | None:
    """The innermost skill in the traceback of ``exc``, if any."""
    name, tb = None, exc.__traceback__
    while tb is not None:
        owner = tb.tb_frame.f_locals.get("self")
        if isinstance(owner, Skill):
            name = owner.name
        tb = tb.tb_next
    return name


@contextmanager
def _signals(runner: Runner):
    """SIGINT/SIGTERM ask the runner to stop cleanly after this tick; a
    second one, while that tick still runs, ends it there (SecondSignal)."""

    def handler(signum, _frame):
        name = signal.Signals(signum).name
        if runner._stop_reason is None:
            runner.request_stop(f"stopped by {name}")
            return
        stop = SecondSignal(f"stopped by a second {name} while a tick did not end")
        if runner._observing:
            runner._hard_stop = stop  # raised once the observers have the tick
        else:
            raise stop

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
