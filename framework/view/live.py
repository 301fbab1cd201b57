"""A running mission as the page's source: a tick observer that remembers.

:class:`LiveFeed` is one of the runner's observers. On the tick's thread it
only keeps references (the tick record the runner made anyway, the world
values of that tick, a shallow blackboard copy every ``SNAPSHOT_EVERY``
ticks) and wakes the server only when the server asked for it: when a head
is due by the server's pacing (:attr:`LiveFeed.due_s`, a float compare, no
lock), so with no page open, or while a page draws, or between the spaced
heads of an unpaced run, the server's thread sleeps and never takes the GIL.
The server builds the page's JSON on its own thread from what was kept. So
the page drops frames when it cannot keep up, the mission never waits for
it. It answers the same questions as
:class:`~reparto.framework.view.logsource.LogSource`, so a page opened
mid-run gets the history so far, and the same page works on either.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from .. import kinds
from ..log import foxglove as fx
from ..log import scene3d
from ..log.events import DueEvents, event_record
from ..log.selection import subsample
from ..observer import TickObserver
from ..ticks import NodeInfo, Telemetry, TickRecord
from ..world import Pose2D, SiteInfo
from . import model

SNAPSHOT_EVERY = 100
"""Ticks between the shallow blackboard copies a state is rebuilt from."""
CPU_BUDGET = 0.02
"""On an unpaced run (``--speed max``), the live feed's share of the
machine: a page update costs a state built and encoded here and a redraw in
the browser (both measured), and updates are spaced so that their cost is at
most this fraction of the time between them. A paced run leaves the
machine idle between ticks and gets every update (``cpu_budget`` None)."""
CAMERA_FRAMES = 20
"""Wrist-camera frames kept (the newest); the written log has them all."""
OBJECTS_EVERY = 5
"""Ticks between looks at where the parcels are (they move only when carried)."""
PARTICLES_PERIOD_S = 0.5
"""Mission time between kept particle clouds (as the log: at most 2 Hz)."""


def _big(value: Any) -> bool:
    return (isinstance(value, np.ndarray) and value.nbytes > 1024) or (
        isinstance(value, (list, tuple)) and len(value) > 64
    )


class ViewerError(RuntimeError):
    """Serving the live page failed (the server said why): the run is an error."""


class _Big(NamedTuple):
    """A large value written at tick ``index`` (a localizer writes
    thousands of particles every tick), kept as its shape only: an hour of
    ticks in memory must not hold an hour of particle clouds, and
    summarising each on the tick's thread would cost the mission time. The
    newest write of each key is kept whole (:attr:`LiveFeed.latest`)."""

    index: int  # type: ignore[assignment]  # the field, not tuple.index
    value_type: str
    shape: tuple

    def line(self) -> str:
        return (
            f"{self.value_type}{self.shape}"
            if self.value_type == "ndarray"
            else f"{self.value_type} of {self.shape[0]}"
        )


def _slim(values: dict[str, Any], index: int, latest: dict[str, tuple[int, Any]]) -> dict[str, Any]:
    out = {}
    for k, v in values.items():
        if _big(v):
            last = latest.get(k)
            if last is None or last[1] is not v:
                latest[k] = (index, v)
                last = latest[k]
            out[k] = (
                _Big(last[0], "ndarray", tuple(v.shape))
                if isinstance(v, np.ndarray)
                else _Big(last[0], type(v).__name__, (len(v),))
            )
        else:
            out[k] = v
    return out


def thin(a: np.ndarray, limit: int) -> np.ndarray | None:
    """Up to ``limit`` (x, y) rows of an array of points or poses, evenly
    spaced (the rows :func:`model.points` picks), as a new float array, not
    yet rounded: cheap enough for the tick's thread (a slice, no list), an
    array a tenth of a list's memory. None if it is not such an array."""
    if a.ndim != 2 or a.shape[1] < 2 or not len(a):
        return None
    try:
        a = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        return None
    return np.array(subsample(a, limit)[:, :2])


class _World(NamedTuple):
    est: Any
    truth: Pose2D | None
    particles: Any
    scan: Any
    route: Any
    obstacles: Any
    objects: Any


class LiveFeed(TickObserver):
    """Keeps a running mission for the page; ``notify`` wakes the server.

    ``site``: the map and named places (``World.site()``)."""

    name = "live view"

    def __init__(
        self, site: SiteInfo | None = None, notify: Callable[[], None] | None = None, scene_events: Sequence = ()
    ):
        self.site = site
        self.events = DueEvents(scene_events)
        """The scene's events still to come (the timeline marks each at its tick, as the log's ``/events``)."""
        self.footprint: list[list[float]] | None = None
        """The robot's footprint in its base frame (:func:`model.footprint` of its model)."""
        self.notify = notify
        self.failure: str | None = None
        """Set by the server when serving this run failed (one line): the
        next tick, or the run's end, raises it, so the run ends as ERROR (a
        viewer that went wrong is never a success)."""
        self.due_s = math.inf
        """When (``time.perf_counter`` s) the server wants to be woken: the first
        tick at or after it calls ``notify``, once for each value set. Written
        only by the server (its pacing: a page open and ready, the spacing
        passed), read here; inf: nothing wanted."""
        self._woken_for = math.inf  # the due_s the last wake answered (written here only)
        self.cpu_budget: float | None = None
        """Fraction of the time the page's updates may cost (:data:`CPU_BUDGET`
        on an unpaced run); None: every update, at most every
        :data:`~reparto.framework.view.server.NOTIFY_PERIOD_S`."""
        self.nodes: list[NodeInfo] = []
        self.records: list[TickRecord] = []
        self.worlds: list[_World] = []
        self.snapshots: dict[int, dict[str, Any]] = {}
        self.frames: deque = deque(maxlen=CAMERA_FRAMES)
        self.timeline: model.Timeline | None = None
        """Built from ``records`` on the server's thread (:meth:`timeline_json`)."""
        self.event_records: list[tuple[int, dict[str, Any]]] = []
        """(tick index, its ``/events`` record) of the scene's events that happened."""
        self._timeline_done = 0  # records in the timeline
        self._events_done = 0  # event records in the timeline
        self.outcome: dict[str, Any] | None = None
        self.latest: dict[str, tuple[int, Any]] = {}
        """Key -> (tick index, value) of the newest large value written."""
        self.tick_s = 0.0
        """Seconds spent in ``on_tick`` on the tick's thread (what the mission pays the feed), by the
        wall clock: an upper bound of its CPU (a preemption inside it counts too)."""
        self._objects: tuple = ((), None)
        self._scan: Any = None  # the last LaserScan
        self._particles: tuple = (None, -1e9, None)  # the array seen, when kept, the kept points
        self._kinds = kinds.KindKeys()
        self._lock = threading.Lock()

    def watch(self, site: SiteInfo | None, robot_urdf=None, scene_events: Sequence = (), robot_frames=None) -> None:
        """The world the run is in, once it is built: the map and places,
        the robot's URDF (its footprint, as the log's /robot/model gives
        it, on the base of ``robot_frames``) and the scene's events."""
        self.site = site
        self.footprint = (
            model.footprint([scene3d.urdf_entities(0.0, robot_urdf)], robot_frames.base if robot_frames else None)
            if robot_urdf is not None
            else None
        )
        self.events = DueEvents(scene_events)

    # ------------------------------------------------------ the observer
    def on_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        self.nodes = list(nodes)
        with self._lock:
            self.timeline = model.Timeline(self.nodes)
            self._timeline_done, self._events_done = len(self.records), len(self.event_records)
        self._kinds = kinds.KindKeys(self.nodes)
        self._wake()

    def on_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        if self.failure is not None:
            raise ViewerError(self.failure)
        t0 = time.perf_counter()  # not thread_time: a system call (~1 us, a point to be preempted) twice a tick
        self._keep(record, telemetry, blackboard)
        due = self.due_s
        if t0 >= due and due != self._woken_for and self.notify is not None:
            self._woken_for = due
            self.notify()
        self.tick_s += time.perf_counter() - t0

    def _keep(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        index = len(self.records)
        if index % SNAPSHOT_EVERY == 0:
            self.snapshots[index] = _slim(dict(blackboard.items()), index, self.latest)
        objects = self._objects[1]
        if index % OBJECTS_EVERY == 0 and telemetry is not None and telemetry.object_poses_true:
            key = tuple(
                (k, round(float(T[0][3]), 3), round(float(T[1][3]), 3)) for k, T in telemetry.object_poses_true.items()
            )
            if key != self._objects[0]:
                self._objects = (key, {k: [x, y] for k, x, y in key})
                objects = self._objects[1]
        self._kinds.update(record.blackboard)
        particles = self._kinds.get(blackboard, kinds.PARTICLES)
        seen, kept_t, kept = self._particles
        if particles is not seen and record.t_s - kept_t >= PARTICLES_PERIOD_S - 1e-9:
            kept = thin(particles, model.MAX_PARTICLES) if isinstance(particles, np.ndarray) else None
            self._particles = (particles, record.t_s, kept)
        if telemetry is not None and telemetry.scan is not None:
            self._scan = telemetry.scan  # the last scan, as the log's reader finds it
        self.worlds.append(
            _World(
                self._kinds.get(blackboard, kinds.POSE_ESTIMATE),
                telemetry.robot_pose_true if telemetry else None,
                kept,
                self._scan,
                self._kinds.get(blackboard, kinds.ROUTE),
                self._kinds.get(blackboard, kinds.OBSTACLES),
                objects,
            )
        )
        if telemetry is not None and telemetry.new_frames:
            self.frames.extend(telemetry.new_frames)
        if record.blackboard and any(_big(v) for v in record.blackboard.values()):
            r = record  # the constructor, not dataclasses.replace (a quarter of its cost)
            record = TickRecord(
                r.tick, r.t_s, r.root_status, r.nodes, _slim(r.blackboard, index, self.latest), r.messages
            )
        for ev in self.events.pop_due(record.t_s) if self.events else ():
            self.event_records.append((index, event_record(record.tick, record.t_s, ev)))
        self.records.append(record)  # after its events: the timeline, catching up, takes both

    def timeline_json(self) -> dict[str, Any]:
        """The timeline of the ticks so far (:class:`model.Timeline`),
        brought up to date here, on the server's thread, when a page asks:
        the tick's thread only appends the records."""
        with self._lock:
            if self.timeline is None:
                return {"bars": [], "markers": [], "ticks": 0}
            records, events, n = self.records, self.event_records, len(self.records)
            for i in range(self._timeline_done, n):
                self.timeline.add(records[i])
                while self._events_done < len(events) and events[self._events_done][0] == i:
                    self.timeline.add_event(events[self._events_done][1])
                    self._events_done += 1
            self._timeline_done = n
            return self.timeline.json()

    def on_close(self, outcome) -> None:
        self.outcome = outcome.as_dict()
        self._wake()
        if self.failure is not None and outcome.status != "ERROR":  # it failed after the last tick
            raise ViewerError(self.failure)

    def _wake(self) -> None:
        """Wake the server now (the structure is known, the run ended)."""
        if self.notify is not None:
            self.notify()


class LiveSource:
    """What :class:`LiveFeed` kept, answered like a log."""

    live = True

    def __init__(self, feed: LiveFeed, mission: str = "", path: str = ""):
        self.feed, self.mission, self.path = feed, mission, path
        self._for_site: SiteInfo | None = None
        self._grid: Any = None  # (cells, info) of the map grid
        self._site: dict[str, Any] | None = None
        self._map_png: bytes | None = None
        self._shown: dict[str, tuple[Any, str]] = {}  # key -> (value object, its line): arrays are summarised once

    def _load_site(self) -> None:
        """The map and places, once the feed has them (the world is built
        after the server started)."""
        site = self.feed.site
        if site is None or site is self._for_site:
            return
        self._grid = fx.grid_cells(fx.grid(0.0, site.map))
        self._site = {"locations": site.locations, "tables": site.tables}
        self._map_png = model.map_png(self._grid[0])
        self._for_site = site

    @property
    def head(self) -> int | None:
        recs = self.feed.records
        return recs[-1].tick if recs else None

    def meta(self) -> dict[str, Any]:
        self._load_site()
        recs = self.feed.records
        first = recs[0] if recs else None
        last = recs[-1] if recs else None
        dt = (last.t_s - first.t_s) / (last.tick - first.tick) if first and last and last.tick > first.tick else 0.05
        return {
            "source": "live",
            "live": True,
            "running": self.feed.outcome is None,
            "path": self.path,
            "mission": self.mission,
            "seed": "",
            "outcome": self.feed.outcome,
            "warnings": [],
            "indexed": False,
            "nodes": [model.node_json(n) for n in self.feed.nodes],
            "ticks": len(recs),
            "first_tick": first.tick if first else 0,
            "last_tick": last.tick if last else 0,
            "t0": first.t_s if first else 0.0,
            "t1": last.t_s if last else 0.0,
            "dt_s": dt,
            "site": model.site_json(self._site, self._grid),
            "has_camera": bool(self.feed.frames),
            "footprint": self.feed.footprint,
        }

    def map_png(self) -> bytes | None:
        self._load_site()
        return self._map_png

    def tick_near(self, t_s: float) -> int:
        recs = self.feed.records
        if not recs:
            return 0
        lo, hi = 0, len(recs) - 1
        while lo < hi:  # the last tick at or before t_s
            mid = (lo + hi + 1) // 2
            if recs[mid].t_s <= t_s + 1e-9:
                lo = mid
            else:
                hi = mid - 1
        return recs[lo].tick

    def state(self, tick: int) -> dict[str, Any] | None:
        feed = self.feed
        n = len(feed.records)
        if n == 0:
            return None
        first = feed.records[0].tick
        i = max(0, min(n - 1, int(tick) - first))
        rec, w = feed.records[i], feed.worlds[i]
        base = (i // SNAPSHOT_EVERY) * SNAPSHOT_EVERY
        bb = dict(feed.snapshots.get(base, {}))
        for r in feed.records[base + 1 : i + 1]:
            bb.update(r.blackboard)
        out = model.tick_json(rec)
        scan = w.scan
        out.update(
            blackboard=self._blackboard(bb),
            world={
                "est": model.pose(w.est) if isinstance(w.est, Pose2D) else None,
                "truth": model.pose(w.truth),
                "particles": np.round(w.particles, 3).tolist() if w.particles is not None else None,
                "scan": model.scan_json(
                    scan.stamp_s, scan.angle_min_rad, scan.angle_increment_rad, list(scan.ranges_m), scan.T_base_laser
                )
                if scan is not None
                else None,
                "route": model.points(w.route, model.MAX_ROUTE_POINTS),
                "obstacles": model.points(w.obstacles, model.MAX_OBSTACLES),
                "objects": w.objects or {},
            },
            camera_t=self._frame_t(rec.t_s),
            warnings=[],
        )
        return out

    def _blackboard(self, bb: dict[str, Any]) -> dict[str, str]:
        """:func:`model.blackboard_json` of a live blackboard, each value
        formatted once per object written (a write binds a new object)."""
        out = {}
        for key, value in sorted(bb.items()):
            if isinstance(value, _Big):  # whole only if it is still the newest write of its key
                last = self.feed.latest.get(key)
                if last is None or last[0] != value.index:
                    out[key] = value.line()
                    continue
                value = last[1]
            hit = self._shown.get(key)
            if hit is None or hit[0] is not value:
                hit = (value, model.blackboard_json({key: value}, logged=False)[key])
                self._shown[key] = hit
            out[key] = hit[1]
        return out

    def _frame_t(self, t_s: float) -> float | None:
        best = None
        for f in list(self.feed.frames):
            if f.stamp_s <= t_s + 1e-9 and t_s - f.stamp_s <= 3.0:
                best = f.stamp_s
        return best

    def camera(self, t_s: float) -> bytes | None:
        for f in reversed(list(self.feed.frames)):
            if f.stamp_s <= t_s + 1e-6:
                return bytes(fx.compressed_image(f).data)
        return None

    def timeline(self) -> dict[str, Any]:
        return self.feed.timeline_json()
