"""The tick model: what one tick of a mission is, as the runner records it.

The runner produces these plain records; the MCAP recorder writes them and
replay reads them back into the same classes, so "what the tree did" has one
definition that both sides share.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .world import CameraFrame, JointStates, LaserScan, Odometry, Pose2D


@dataclass(frozen=True)
class NodeInfo:
    """One node of the built tree.

    ``id`` is stable for a given mission file (pre-order index); ``kind`` is
    the mission-format node type (``sequence``, ``retry``, ``skill``...);
    ``skill`` the registered skill name for leaves; ``source`` the
    ``path:line:col`` of the node in the mission file; ``ports`` the
    skill's remapped ports (port name -> blackboard key; ports not remapped
    are left out); ``kinds`` the blackboard key -> port kind of each port
    the skill writes that declares a kind (after remapping: what the log
    and the viewer draw, :mod:`reparto.framework.kinds`).
    """

    id: int
    name: str
    kind: str
    parent: int | None
    children: tuple[int, ...] = ()
    skill: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    ports: dict[str, str] = field(default_factory=dict)
    kinds: dict[str, str] = field(default_factory=dict)


class NodeTick(NamedTuple):
    """A visited node's state after a tick (a tuple: thousands are made per
    second, so it must be cheap to build)."""

    id: int
    status: str
    feedback: str = ""


@dataclass(frozen=True)
class LogMessage:
    """A message a skill or the runner emitted during a tick."""

    level: str  # DEBUG, INFO, WARNING, ERROR
    source: str  # node name or "runner"
    text: str


@dataclass(frozen=True)
class TickRecord:
    """Everything the tree did in one tick."""

    tick: int
    t_s: float
    root_status: str
    nodes: tuple[NodeTick, ...]
    blackboard: dict[str, Any] = field(default_factory=dict)
    messages: tuple[LogMessage, ...] = ()


class LazyPoses(Mapping[str, np.ndarray]):
    """Named 4x4 poses read from the world when first looked at.

    A backend hands its truth's link and object poses this way: each costs a
    physics-engine call, and the log writes them at most ``tf_hz`` (every
    other tick), so a tick that looks at none pays none. ``read()`` gives the
    poses; ``current()`` says whether it still gives this tick's (false
    once the world stepped): looked at after that, the poses raise instead
    of being the next step's. :meth:`read` hands the whole dict at once (a
    reader that goes through names and matrices need not pay a Python call
    for each look).
    """

    __slots__ = ("_read", "_current", "_poses")

    def __init__(self, read: Callable[[], dict[str, np.ndarray]], current: Callable[[], bool]):
        self._read, self._current = read, current
        self._poses: dict[str, np.ndarray] | None = None

    def read(self) -> dict[str, np.ndarray]:
        """The poses, name -> 4x4 (read now if not yet; raises once the world stepped)."""
        return self._get()

    def _get(self) -> dict[str, np.ndarray]:
        poses = self._poses
        if poses is None:
            if not self._current():
                raise RuntimeError("telemetry poses looked at after the world stepped: read them in on_tick")
            poses = self._poses = self._read()
        return poses

    def __getitem__(self, name: str) -> np.ndarray:
        return self._get()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())

    def values(self):
        return self._get().values()

    def items(self):
        return self._get().items()


@dataclass
class Telemetry:
    """What the robot sensed and where things truly were, after a tick.

    Filled by the world backend for the logger; ``*_true`` fields are ground
    truth and must never reach a skill. ``object_poses_true`` and
    ``link_poses_true`` may be :class:`LazyPoses` (read when looked at,
    within the tick's ``on_tick``).
    """

    t_s: float
    odometry: Odometry | None = None
    scan: LaserScan | None = None
    joints: JointStates | None = None
    new_frames: list[CameraFrame] = field(default_factory=list)
    robot_pose_true: Pose2D | None = None
    object_poses_true: Mapping[str, np.ndarray] = field(default_factory=dict)
    link_poses_true: Mapping[str, np.ndarray] = field(default_factory=dict)
