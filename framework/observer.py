"""Tick observers: the runner's one extension point for whoever watches a run.

The log recorder, the terminal progress line and the live viewer all watch
the same thing, so they get the same three calls (BehaviorTree.CPP's
``StatusChangeLogger`` is the model)::

    on_structure(nodes, t_s)                  the tree as built, before the first tick
    on_tick(record, telemetry, blackboard)    after every tick, before the world steps
    on_close(outcome)                         exactly once, when the run has ended

``record`` is the tick's :class:`~reparto.framework.ticks.TickRecord` (the
log's tick model), ``telemetry`` what the robot sensed and where things
truly were (``None`` without a world, or when no observer asked for it),
``blackboard`` a read-only view of the whole blackboard after the tick.
Observers are called in the order they were given, on the runner's thread,
on the tick's critical path: keep ``on_tick`` cheap (drop frames rather
than slow the mission).

**An observer that raises is an error of the run, never a success.** If
``on_structure`` or ``on_tick`` raises, the runner stops the mission at
that tick (running skills are stopped, the world is closed) and the run's
outcome is ``ERROR`` with the observer's error as the reason; every
observer, the failing one included, still gets ``on_close`` with that
outcome (so a log is finalized and says why it ends). If ``on_close``
raises, the other observers are still closed and an outcome that was not
already ``ERROR`` becomes ``ERROR``; the observers closed before the
failure have seen the earlier outcome. The runner never lets an observer's
exception escape as a traceback; it returns the ``ERROR`` outcome.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .runner import Outcome
    from .ticks import NodeInfo, Telemetry, TickRecord


class TickObserver:
    """Base class (optional: the runner only calls the three methods) whose
    callbacks do nothing; override the ones you need."""

    needs_telemetry: bool = True
    """Whether ``on_tick`` reads ``telemetry``; the runner asks the world for
    it only if some observer does (it costs ~0.1 ms a tick)."""

    def on_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        """The tree as built (pre-order ``NodeInfo`` list), at mission time ``t_s``."""

    def on_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        """One tick has been ticked; the world has not stepped yet."""

    def on_close(self, outcome: Outcome) -> None:
        """The run has ended with ``outcome`` (called once, also after errors)."""


class ObserverError(Exception):
    """An observer raised; the run ends as ``ERROR`` with this as the reason."""

    def __init__(self, observer: Any, stage: str, exc: BaseException):
        self.observer, self.stage, self.exc = observer, stage, exc
        super().__init__(f"{observer_name(observer)}.{stage} failed: {type(exc).__name__}: {exc}")


def observer_name(observer: Any) -> str:
    """How an observer is named in an outcome's reason: its ``name``
    attribute, else its class name."""
    name = getattr(observer, "name", None)
    return name if isinstance(name, str) and name else type(observer).__name__
