"""Port kinds: what a blackboard value is *for* the framework's consumers.

The recorder, the viewer, replay and the run analysis draw and count a few
things about every mission: where the robot believes it is, the particles
of its estimator, the route it follows, the obstacles it recorded, whether
it is localized, and how often it planned. The framework must not know
which skill writes them or under which key (a mission can remap any port,
``ports: {route: route_out}``), so a skill says it on its port::

    writes = {"route": Port(list, "the planned route", kind="route")}

and the consumers find the key from the tree: :func:`keys_by_kind` over the
built nodes' :attr:`~reparto.framework.ticks.NodeInfo.kinds` (blackboard key
-> kind of each port the node *writes*, after remapping; the log's
/tree/structure carries them, so a log alone is enough).

Two writers of one kind under different keys (two planners writing
``route_a`` and ``route_b``): the consumers show the one *written last*
(:class:`KindKeys`), as a robot has one current route, one current pose
estimate. A node that writes a ``route`` port is a planner: its runs after
the first are replans.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

POSE_ESTIMATE = "pose_estimate"
PARTICLES = "particles"
ROUTE = "route"
OBSTACLES = "recorded_obstacles"
LOCALIZED = "localized"

KINDS: dict[str, str] = {
    POSE_ESTIMATE: "a Pose2D, the base pose estimate in the world frame: /robot/pose, frame base_est, the pose error",
    PARTICLES: "an N x 3 array (x, y, yaw) of the estimator's particles: /particles",
    ROUTE: "a list of Pose2D (or N x 2/3 array) the base follows: /route; its writer is a planner (replans)",
    OBSTACLES: "K x 2 world points of obstacles the map lacks: /map/obstacles, the viewer's map",
    LOCALIZED: "a bool, the estimate is trusted: written False after True is a loss (the viewer's timeline)",
}
"""Every port kind, with what its value is and where the framework shows it."""


def written_kinds(writes: Mapping[str, Any], ports: Mapping[str, str]) -> dict[str, str]:
    """Blackboard key -> kind of each written port that declares a kind,
    under the key ``ports`` (the mission's remapping) stores it."""
    return {ports.get(name, name): p.kind for name, p in writes.items() if getattr(p, "kind", None)}


def keys_by_kind(nodes: Iterable[Any]) -> dict[str, tuple[str, ...]]:
    """Kind -> the blackboard keys written as that kind, in tree order
    (each once), from nodes carrying ``kinds`` (key -> kind)."""
    out: dict[str, list[str]] = {}
    for n in nodes:
        for key, kind in (getattr(n, "kinds", None) or {}).items():
            keys = out.setdefault(kind, [])
            if key not in keys:
                keys.append(key)
    return {kind: tuple(keys) for kind, keys in out.items()}


def writers_of(nodes: Iterable[Any], kind: str) -> list[Any]:
    """The nodes that write a port of ``kind`` (e.g. the planners, for ``route``)."""
    return [n for n in nodes if kind in (getattr(n, "kinds", None) or {}).values()]


class KindKeys:
    """Which blackboard key holds each kind *now*: the key of that kind
    written last (before any write, the first in tree order).

    Fed each tick's writes (:meth:`update`); :meth:`get` reads the current
    key's value from a blackboard. A tree with one key per kind (the usual
    case) never switches, and costs a dict lookup a kind per tick.
    """

    def __init__(self, nodes: Iterable[Any] = ()):
        self.keys = keys_by_kind(nodes)
        self._current = {kind: keys[0] for kind, keys in self.keys.items()}
        self._several = {kind: keys for kind, keys in self.keys.items() if len(keys) > 1}

    def update(self, writes: Mapping[str, Any] | None) -> None:
        """This tick's blackboard writes (key -> value)."""
        if not writes:
            return
        for kind, keys in self._several.items():
            for key in keys:
                if key in writes:
                    self._current[kind] = key

    def key(self, kind: str) -> str | None:
        """The key that holds ``kind`` now, or None (nothing in the tree writes it)."""
        return self._current.get(kind)

    def get(self, blackboard: Mapping[str, Any], kind: str, default: Any = None) -> Any:
        key = self._current.get(kind)
        return default if key is None else blackboard.get(key, default)
