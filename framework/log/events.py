"""Scene events as the log records them: one ``/events`` record each.

A scene file's ``events`` (the robot kidnapped, an obstacle added or
removed) happen to the world unseen by the robot. The log draws them in 3D
(``/scene``) and, so that a tool can list them without decoding 3D
entities, records each as a ``reparto.SceneEvent`` at the first tick at or
after its time: the recorder and the live viewer both take them from the
scene's event list with :class:`DueEvents`, so a log and a live run mark
the same events at the same ticks.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def event_text(event) -> str:
    """The event in words, as the viewer's timeline labels it."""
    if event.kind == "kidnap" and event.pose is not None:
        p = event.pose
        return f"kidnap: robot put at ({p.x:.2f}, {p.y:.2f}) m"
    if event.kind == "add_obstacle":
        name = event.obstacle.name if event.obstacle is not None else event.name
        return f"obstacle {name} added"
    if event.kind == "remove_obstacle":
        return f"obstacle {event.name} removed"
    return event.kind


def event_record(tick: int, t_s: float, event) -> dict[str, Any]:
    """The ``/events`` body of ``event`` (a :class:`~reparto.framework.scene.SceneEvent`)
    seen at tick ``tick`` (sim time ``t_s``)."""
    pose = event.pose
    name = event.obstacle.name if event.kind == "add_obstacle" and event.obstacle is not None else event.name
    return {
        "tick": int(tick),
        "t_s": float(t_s),
        "at_s": float(event.at_s),
        "kind": event.kind,
        "name": name,
        "pose": [float(pose.x), float(pose.y), float(pose.yaw)] if pose is not None else None,
        "source": event.source,
        "text": event_text(event),
    }


class DueEvents:
    """A scene's events in time order; :meth:`pop_due` hands over those due by a tick."""

    def __init__(self, events: Iterable = ()):
        self._events = sorted(events, key=lambda e: e.at_s)

    def __len__(self) -> int:
        """Events still to come."""
        return len(self._events)

    def pop_due(self, t_s: float) -> list:
        """The events at or before ``t_s`` not handed over yet (usually none)."""
        n = 0
        while n < len(self._events) and self._events[n].at_s <= t_s + 1e-9:
            n += 1
        due, self._events = self._events[:n], self._events[n:]
        return due
