"""One path from a mission file to a finished run: :func:`run_mission`.

``reparto run``, ``reparto batch``'s workers, the benchmarks and the
end-to-end tests all start a mission the same way::

    prepare(path, seed=..., overrides=..., start=..., scene=..., world=...)
        -> load the mission, apply overrides, validate (the scene loaded once,
           for validation and for the world), resolve and check the start once
    MissionRun.make_backend()  -> the simulated world, renderer warmed
    MissionRun.run(...)        -> Runner(...).run() -> Outcome

:func:`prepare` raises :class:`~reparto.framework.errors.InputError` (every
problem, ``path:line:col``) before anything is built, so a caller can report
bad input apart from a failed run.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import Diagnostic, InputError
from .mission import Mission
from .observer import TickObserver
from .registry import Registry, installed
from .runner import Outcome, Runner
from .validate import load_checked
from .world import Pose2D

if TYPE_CHECKING:
    from .log.process import LogProcess


def parse_start(value: Any, mission: Mission, *, from_argument: bool) -> Pose2D | str:
    """A start pose from ``--start`` text, a Pose2D, or the mission's
    ``world: start`` (a location name, ``random``, ``x,y,yaw`` or
    ``{x, y, yaw}``); not yet checked against the scene."""
    if isinstance(value, Pose2D):
        return value
    if isinstance(value, dict):
        try:
            return Pose2D(float(value["x"]), float(value["y"]), float(value.get("yaw", 0.0)))
        except (KeyError, TypeError, ValueError):
            loc = mission.world_loc
            raise InputError(
                Diagnostic(mission.path, loc.line, loc.col, "world start must be {x, y, yaw} in metres/radians")
            ) from None
    if isinstance(value, str) and value.count(",") == 2:
        try:
            return Pose2D(*map(float, value.split(",")))
        except ValueError:
            where = (
                ("--start", 1, 1) if from_argument else (mission.path, mission.world_loc.line, mission.world_loc.col)
            )
            raise InputError(Diagnostic(*where, f"expected x,y,yaw numbers, got {value!r}")) from None
    return value


def resolve_start(start: Pose2D | str, scene, mission: Mission, *, from_argument: bool) -> Pose2D | str:
    """The one check of a start against the scene: a location name becomes
    its pose; ``random`` stays (drawn by the backend from the seed); a pose
    must be on the floor with the robot's footprint clear of walls,
    furniture, tables and obstacles (:meth:`Scene.pose_problem`, no simulator)."""
    loc = mission.world.loc_of("start") if hasattr(mission.world, "loc_of") else mission.world_loc
    where = ("--start", 1, 1) if from_argument else (mission.path, loc.line, loc.col)
    if isinstance(start, Pose2D):
        problem = scene.pose_problem(start)
        if problem:
            raise InputError(
                Diagnostic(*where, f"start {start.x:g},{start.y:g},{start.yaw:g} {problem} (scene '{scene.name}')")
            )
        return start
    if start == "random":
        return start
    if isinstance(start, str) and start in scene.locations:
        return scene.locations[start]
    raise InputError(
        Diagnostic(
            *where,
            f"unknown start {start!r}",
            f"a location of scene '{scene.name}' ({', '.join(sorted(scene.locations))}), 'random', or x,y,yaw",
        )
    )


@dataclass
class MissionRun:
    """A validated mission, its scene, start and world options: everything
    a run needs except the world itself. Runs only once per backend."""

    mission: Mission
    scene: Any
    seed: int = 0
    start: Pose2D | str = "home"
    start_name: str = "home"
    """The start as given (a location name, ``random``, or ``x,y,yaw``), for logs and tables."""
    world_options: dict[str, Any] = field(default_factory=dict)
    registry: Registry | None = None
    runner: Runner | None = field(default=None, repr=False)

    def make_backend(self, warm_renderer: bool = True):
        """The simulated world at the start pose; with ``warm_renderer`` the
        render pipelines are compiled now (once per process), not in the
        mission's first camera frame."""
        from .sim import make_backend

        backend = make_backend(self.scene, seed=self.seed, start=self.start, **self.world_options)
        if warm_renderer and hasattr(backend, "warm_up_renderer"):
            backend.warm_up_renderer()
        return backend

    def metadata(self, command_line: str = "") -> dict[str, str]:
        """The log's metadata record: what reproduces this run."""
        from importlib.metadata import version

        versions = {}
        for dist in ("reparto", "py_trees", "sapien", "numpy", "mcap"):
            try:
                versions[dist] = version(dist)
            except Exception:  # noqa: BLE001
                versions[dist] = "unknown"
        m = self.mission
        return {
            "mission_name": m.name,
            "mission_path": m.path,
            "mission_text": m.text,
            "mission_included": json.dumps(m.included),
            "scene": str(self.scene.path),
            "seed": str(self.seed),
            "start": self.start_name,
            "world": json.dumps(self.world_options, default=str),
            "overrides": json.dumps(dict(m.blackboard.items()), default=str),
            "command_line": command_line,
            "versions": json.dumps(versions),
            "wall_clock_start_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }

    def run(
        self,
        *,
        backend=None,
        log: str | Path | None = None,
        observers: Sequence[TickObserver] = (),
        command_line: str = "",
        time_limit_s: float | None = None,
        realtime: bool | float = False,
        handle_signals: bool = False,
        warm_renderer: bool = True,
        log_process: LogProcess | None = None,
    ) -> Outcome:
        """Tick the mission to its end and return its outcome; the runner
        stays in ``self.runner``. ``backend`` defaults to
        :meth:`make_backend`; ``log`` writes an MCAP log there (a
        :class:`~reparto.framework.log.ProcessRecorder`, the first
        observer); ``observers`` watch the run after it (a recorder of
        your own, progress, a live view: see :mod:`~reparto.framework.observer`);
        ``warm_renderer`` as in :meth:`make_backend`; ``log_process``: the
        log writer's process, started ahead (:func:`start_log_process`) so
        that its imports overlap the caller's set-up; by default it starts
        here, before the world is built. A ``log_process`` that serves the
        live page (:meth:`~reparto.framework.log.process.LogProcess.serve`)
        is fed the run with or without ``log``; it goes on serving after
        the run (its ``wait_for_ctrl_c``)."""
        writer = log_process
        serving = writer is not None and writer.serving  # it serves the live page: a recorder even without a log
        if log is not None:
            writer = writer or start_log_process()
        watchers = list(observers)
        try:
            backend = backend if backend is not None else self.make_backend(warm_renderer)
            if log is not None or serving:
                from .log.process import ProcessRecorder, ViewRecorder

                if log is not None:
                    Path(log).parent.mkdir(parents=True, exist_ok=True)
                metadata, site = self.metadata(command_line), backend.world.site()
                assert writer is not None  # started above, or serving
                recorder = (ViewRecorder if serving else ProcessRecorder)(
                    str(log) if log is not None else None,
                    metadata,
                    site=site,
                    process=writer,
                    **log_world(self.scene, backend),
                )
                watchers.insert(0, recorder)
        except BaseException:  # no world, or no log: the waiting log process ends, no file made
            if writer is not None:
                writer.discard()
            raise
        if log is None and writer is not None and not serving:  # started ahead, and no log after all
            writer.discard()
        self.runner = runner = Runner(
            self.mission,
            self.registry or installed(),
            backend,
            seed=self.seed,
            time_limit_s=time_limit_s,
            observers=watchers,
            realtime=realtime,
        )
        return runner.run(handle_signals=handle_signals)


def start_log_process() -> LogProcess:
    """The log writer's process, started now: it imports what it writes
    with on the other core (a few tenths of a second) while this process
    validates and builds its world, and waits for :meth:`MissionRun.run`
    to name the file. Give it to ``run(log_process=...)``, or end it with
    its ``discard()``."""
    from .log.process import LogProcess

    return LogProcess()


def log_world(scene, backend) -> dict[str, Any]:
    """What the log draws in 3D besides the map: the scene (walls,
    furniture, tables, parcels, events) and the robot's URDF, if the
    backend has one, with the names of its frames (the scene's robot's)."""
    robot = getattr(scene, "robot", None)
    return {
        "scene": scene,
        "robot_urdf": getattr(backend, "robot_urdf", None),
        "robot_frames": robot.frames if robot is not None else None,
    }


def preload_skills(mission: Mission, registry: Registry) -> None:
    """Each skill of the mission imports what its ticks need (:meth:`Skill.preload`)."""
    from .mission import expand

    root, _errors = expand(mission)
    for name in sorted({node.type for node in root.walk()} if root is not None else ()):
        cls = registry.get(name)
        if cls is not None:
            cls.preload()


def prepare(
    path: str | Path,
    *,
    seed: int = 0,
    overrides: dict[str, Any] | None = None,
    start: str | Pose2D | None = None,
    scene: str | None = None,
    world: dict[str, Any] | None = None,
    registry: Registry | None = None,
) -> MissionRun:
    """Load, override and validate a mission for one run; raise
    :class:`InputError` with every problem. ``start`` (a location, ``random``,
    ``x,y,yaw`` or a Pose2D) and ``world`` (options of the simulated world)
    override the mission's ``world:``; ``scene`` its ``scene:``."""
    mission, scene_model = load_checked(path, registry, overrides, scene=scene)
    preload_skills(mission, registry or installed())
    if not mission.scene:
        raise InputError(Diagnostic(mission.path, 1, 1, "a run needs a mission with a 'scene'"))
    if scene_model is None:  # validated without the simulator installed
        raise ImportError("the simulated world (reparto.framework.sim) is not available")
    given = start if start is not None else mission.world.get("start", "home")
    parsed = parse_start(given, mission, from_argument=start is not None)
    resolved = resolve_start(parsed, scene_model, mission, from_argument=start is not None)
    options = {k: v for k, v in mission.world.items() if k != "start"} | dict(world or {})
    name = (
        given
        if isinstance(given, str)
        else (f"{parsed.x:g},{parsed.y:g},{parsed.yaw:g}" if isinstance(parsed, Pose2D) else str(given))
    )
    return MissionRun(mission, scene_model, int(seed), resolved, name, options, registry)


def run_mission(
    path: str | Path,
    *,
    seed: int = 0,
    overrides: dict[str, Any] | None = None,
    start: str | Pose2D | None = None,
    scene: str | None = None,
    world: dict[str, Any] | None = None,
    log: str | Path | None = None,
    time_limit_s: float | None = None,
    observers: Sequence[TickObserver] = (),
    realtime: bool | float = False,
    handle_signals: bool = False,
) -> Outcome:
    """Run one mission against the simulated robot and return its
    :class:`~reparto.framework.runner.Outcome` (the same tick stream as
    ``reparto run PATH --seed SEED --set K=V ... --start START``).

    Bad input raises :class:`InputError` before anything runs; ``log`` writes
    the MCAP log there (no report)."""
    run = prepare(path, seed=seed, overrides=overrides, start=start, scene=scene, world=world)
    return run.run(
        log=log, time_limit_s=time_limit_s, observers=observers, realtime=realtime, handle_signals=handle_signals
    )
