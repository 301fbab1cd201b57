"""A running mission as the page's source: what the log holds, kept in memory.

:class:`LiveFeed` keeps a run from its :class:`~reparto.framework.log.selection.LoggedTick` s
(:meth:`LiveFeed.on_logged`): the log's own selection of each tick (compact
blackboard values, the log's particle rate, the scan when it changed, the
parcels' /tf), so the live page shows exactly what the written log will
hold, and one data model serves both sources. ``reparto run --view`` feeds
it in the log writer's process (:mod:`reparto.framework.log.process`), from
the ticks that process receives anyway: the mission's process runs no
server and no feed. As a tick observer (tests, a program's own view) it
selects each tick itself with a :class:`~reparto.framework.log.selection.TickSelector`
and feeds the result to the same method.

It wakes the server only when the server asked for it: when a head is due
by the server's pacing (:attr:`LiveFeed.due_s`, a float compare, no lock),
so with no page open, or while a page draws, the server's thread sleeps.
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

from ..log import foxglove as fx
from ..log import frames as fr
from ..log import scene3d
from ..log.events import DueEvents, event_record
from ..log.selection import LoggedTick, TickSelector
from ..observer import TickObserver
from ..ticks import NodeInfo, NodeTick, Telemetry, TickRecord
from ..world import Pose2D, SiteInfo
from . import model
from .logsource import WINDOW_S

SNAPSHOT_EVERY = 100
"""Ticks between the copies of the (compact) blackboard a state is rebuilt from."""
CPU_BUDGET = 0.02
"""On an unpaced run (``--speed max``), the live feed's share of the
machine: a page update costs a state built and encoded here and a redraw in
the browser (both measured), and updates are spaced so that their cost is at
most this fraction of the time between them. A paced run leaves the
machine idle between ticks and gets every update (``cpu_budget`` None)."""
CAMERA_FRAMES = 20
"""Wrist-camera frames kept (the newest); the written log has them all."""


class ViewerError(RuntimeError):
    """Serving the live page failed (the server said why): the run is an error."""


class _World(NamedTuple):
    """The world at one tick, as the log draws it: the newest of each
    channel written at or before it (arrays shared between ticks, not copied)."""

    est: Pose2D | None
    truth: Pose2D | None
    particles: np.ndarray | None
    """(x, y) rows of the log's particle cloud (/particles), at most :data:`model.MAX_PARTICLES`."""
    particles_t: float
    """Mission time the cloud was written, s (the page shows it only while
    recent: :data:`~reparto.framework.view.logsource.WINDOW_S`, as the log's source)."""
    scan: Any
    route: Any
    obstacles: Any
    objects: dict[str, list[float]] | None
    """Parcel -> its (x, y) in the world frame, m, from the log's /tf."""


class LiveFeed(TickObserver):
    """Keeps a running mission for the page; ``notify`` wakes the server.

    ``site``: the map and named places (``World.site()``); ``robot_frames``:
    the names of the robot's frames on /tf (as the log's)."""

    name = "live view"

    def __init__(
        self,
        site: SiteInfo | None = None,
        notify: Callable[[], None] | None = None,
        scene_events: Sequence = (),
        robot_frames: fr.RobotFrames | None = None,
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
        """One a tick: its nodes, its blackboard writes (compact, as logged) and messages."""
        self.worlds: list[_World] = []
        self.snapshots: dict[int, dict[str, Any]] = {}
        """Record index -> the whole (compact) blackboard after it, every :data:`SNAPSHOT_EVERY` ticks."""
        self.frames: deque = deque(maxlen=CAMERA_FRAMES)
        self.timeline: model.Timeline | None = None
        """Built from ``records`` on the server's thread (:meth:`timeline_json`)."""
        self.event_records: list[tuple[int, dict[str, Any]]] = []
        """(tick index, its ``/events`` record) of the scene's events that happened."""
        self._timeline_done = 0  # records in the timeline
        self._events_done = 0  # event records in the timeline
        self.outcome: dict[str, Any] | None = None
        self.tick_s = 0.0
        """Wall seconds spent keeping ticks (:meth:`on_logged`; as an observer,
        the selection too) on the thread that feeds it: in ``reparto run
        --view`` the log process's, not the mission's."""
        self._bb: dict[str, Any] = {}  # the whole blackboard after the last tick, compact
        self._last: _World = _World(None, None, None, -math.inf, None, None, None, None)
        self._select = TickSelector(robot_frames=robot_frames)
        """The observer's selection (the log's defaults): a tick as the log would write it."""
        self._refine = TickSelector(robot_frames=robot_frames).refine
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
        if robot_frames is not None:
            self._select = TickSelector(robot_frames=robot_frames)
            self._refine = TickSelector(robot_frames=robot_frames).refine

    # ------------------------------------------------------ the observer
    def on_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        self.nodes = list(nodes)
        self._select.structure(self.nodes)
        with self._lock:
            self.timeline = model.Timeline(self.nodes)
            self._timeline_done, self._events_done = len(self.records), len(self.event_records)
        self._wake()

    def on_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        """As an observer: the tick selected as the log selects it, then kept (:meth:`on_logged`)."""
        if self.failure is not None:
            raise ViewerError(self.failure)
        t0 = time.perf_counter()
        lt = self._select(record, telemetry, blackboard)
        self.tick_s += time.perf_counter() - t0
        self.on_logged(lt)

    def on_logged(self, lt: LoggedTick) -> None:
        """Keep one tick as the log holds it (refined here if the log's
        writer has not: its /tf is what places the parcels) and wake the
        server if it asked to be."""
        t0 = time.perf_counter()  # not thread_time: a system call (~1 us, a point to be preempted) twice a tick
        self._keep(lt)
        due = self.due_s
        if t0 >= due and due != self._woken_for and self.notify is not None:
            self._woken_for = due
            self.notify()
        self.tick_s += time.perf_counter() - t0

    def _keep(self, lt: LoggedTick) -> None:
        if lt.tf_input is not None:
            self._refine(lt)
        index = len(self.records)
        if lt.writes:
            self._bb.update(lt.writes)
        if lt.snapshot is not None:
            self._bb = dict(lt.snapshot)
        if index % SNAPSHOT_EVERY == 0:
            self.snapshots[index] = dict(self._bb)
        last = self._last
        objects = last.objects
        moved = {
            child: [round(float(T[0][3]), 3), round(float(T[1][3]), 3)]
            for parent, child, T in lt.transforms or ()
            if parent == fx.WORLD and child.startswith("parcel")
        }
        if moved:  # a new dict (the older ticks keep theirs), in the log's source's order
            objects = dict(sorted({**(objects or {}), **moved}.items()))
        particles, particles_t = last.particles, last.particles_t
        if lt.particles is not None:
            particles, particles_t = np.asarray(lt.particles[: model.MAX_PARTICLES, :2], dtype=float), lt.t_s
        world = _World(
            lt.pose_est if lt.pose_est is not None else last.est,
            lt.pose_true if lt.pose_true is not None else last.truth,
            particles,
            particles_t,
            lt.scan if lt.scan is not None else last.scan,
            lt.route if lt.route is not None else last.route,
            lt.obstacles if lt.obstacles is not None else last.obstacles,
            objects,
        )
        self._last = world
        self.worlds.append(world)
        if lt.frames:
            self.frames.extend(lt.frames)
        record = TickRecord(
            lt.tick, lt.t_s, lt.root_status, tuple(NodeTick(*n) for n in lt.nodes), lt.writes or {}, lt.messages
        )
        for ev in self.events.pop_due(record.t_s) if self.events else ():
            self.event_records.append((index, event_record(record.tick, record.t_s, ev)))
        self.records.append(record)  # after its events: the timeline, catching up, takes both

    def timeline_json(self) -> dict[str, Any]:
        """The timeline of the ticks so far (:class:`model.Timeline`),
        brought up to date here, on the server's thread, when a page asks:
        the feeding thread only appends the records."""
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
        self.finish(outcome.as_dict())
        if self.failure is not None and outcome.status != "ERROR":  # it failed after the last tick
            raise ViewerError(self.failure)

    def finish(self, outcome: Mapping[str, Any]) -> None:
        """The run ended with ``outcome`` (an :meth:`Outcome.as_dict`): the page shows it."""
        self.outcome = dict(outcome)
        self._wake()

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
        since_ns = fx.time_ns(rec.t_s) - int(WINDOW_S * 1e9)  # the log's source reads the world over this window
        scan = w.scan if w.scan is not None and fx.time_ns(w.scan.stamp_s) >= since_ns else None
        recent = w.particles is not None and fx.time_ns(w.particles_t) >= since_ns
        out.update(
            blackboard=self._blackboard(bb),
            world={
                "est": model.pose(w.est) if isinstance(w.est, Pose2D) else None,
                "truth": model.pose(w.truth),
                "particles": _rows(w.particles, model.MAX_PARTICLES) if recent else None,
                "scan": model.scan_json(
                    _logged_s(scan.stamp_s),
                    scan.angle_min_rad,
                    scan.angle_increment_rad,
                    list(scan.ranges_m),
                    scan.T_base_laser,
                )
                if scan is not None
                else None,
                "route": _rows(w.route, model.MAX_ROUTE_POINTS),
                "obstacles": model.points(w.obstacles, model.MAX_OBSTACLES),
                "objects": w.objects or {},
            },
            camera_t=self._frame_t(rec.t_s),
            warnings=[],
        )
        return out

    def _blackboard(self, bb: dict[str, Any]) -> dict[str, str]:
        """:func:`model.blackboard_json` of the kept (compact) blackboard, each
        value formatted once per object written (a write binds a new object)."""
        out = {}
        for key, value in sorted(bb.items()):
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


def _rows(a: np.ndarray | None, limit: int) -> list[list[float]] | None:
    """The first ``limit`` (x, y) rows of a logged cloud or route, rounded
    to the mm as the log's source rounds what it reads back (Python's round)."""
    if a is None:
        return None
    return [[round(float(r[0]), 3), round(float(r[1]), 3)] for r in a[:limit]]


def _logged_s(t_s: float) -> float:
    """A stamp as the log gives it back (whole nanoseconds, seconds + nanos)."""
    seconds, nanos = divmod(fx.time_ns(t_s), 1_000_000_000)
    return seconds + nanos * 1e-9
