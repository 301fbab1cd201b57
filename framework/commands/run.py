"""``reparto run MISSION``: validate, build, tick against the world, log."""

from __future__ import annotations

import json
import shlex
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from ..errors import Diagnostic, InputError
from ..mission import Mission
from ..registry import installed
from ..runner import Outcome, Runner
from ..validate import find_scene, load_and_check
from ..world import Pose2D
from ..yamlsrc import parse_yaml

_T0 = time.monotonic()  # import time of the CLI: start-up is measured from here


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run a mission against the simulated robot",
                       description="Validate and run a mission; exit 0 if it succeeds, 1 if it fails.")
    p.add_argument("mission", metavar="MISSION")
    p.add_argument("--seed", type=int, default=0, help="random seed of the run (default 0)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a blackboard parameter (repeatable); VALUE is YAML")
    p.add_argument("--start", help="start pose: a location name, 'random', or x,y,yaw (overrides the mission)")
    p.add_argument("--log", metavar="PATH", help="MCAP log path (default runs/<time>-<mission>/log.mcap)")
    p.add_argument("--no-log", action="store_true", help="do not write a log")
    p.add_argument("--no-report", action="store_true", help="do not write report.html next to the log")
    p.add_argument("--realtime", action="store_true", help="pace mission time to the wall clock")
    p.add_argument("--time-limit", type=float, metavar="SECONDS", help="mission time limit (overrides the mission)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--json", action="store_true", help="print the outcome as JSON")
    p.set_defaults(func=run)


def parse_sets(items: list[str]) -> dict:
    out = {}
    for i, item in enumerate(items, 1):
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise InputError(Diagnostic("--set", i, 1, f"expected KEY=VALUE, got {item!r}"))
        out[key.strip()] = parse_yaml(text, f"--set {key.strip()}") if text.strip() else ""
    return out


def parse_start(text: str | None, mission: Mission):
    value = text if text is not None else mission.world.get("start", "home")
    if isinstance(value, dict):
        try:
            return Pose2D(float(value["x"]), float(value["y"]), float(value.get("yaw", 0.0)))
        except (KeyError, TypeError, ValueError):
            loc = mission.world_loc
            raise InputError(Diagnostic(mission.path, loc.line, loc.col, "world start must be {x, y, yaw} in metres/radians")) from None
    if isinstance(value, str) and value.count(",") == 2:
        try:
            return Pose2D(*map(float, value.split(",")))
        except ValueError:
            raise InputError(Diagnostic("--start", 1, 1, f"expected x,y,yaw numbers, got {value!r}")) from None
    return value


def default_log_path(mission: Mission) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{stamp}-{mission.name}" / "log.mcap"


class TerminalProgress:
    """One self-rewriting status line on a terminal, at most 10 updates/s."""

    def __init__(self, stream=sys.stderr):
        self.stream, self.last = stream, 0.0

    def __call__(self, t_s: float, tick: int, leaf: str, feedback: str) -> None:
        now = time.monotonic()
        if now - self.last < 0.1:
            return
        self.last = now
        line = f"t={t_s:7.1f}s  tick {tick:6d}  {leaf}: {feedback}"
        self.stream.write("\r" + line[:110].ljust(110))
        self.stream.flush()

    def done(self) -> None:
        self.stream.write("\n")


def run(args) -> int:
    overrides = parse_sets(args.set)
    mission = load_and_check(args.mission, overrides=overrides)
    start = parse_start(args.start, mission)
    if not mission.scene:
        raise InputError(Diagnostic(mission.path, 1, 1, "'reparto run' needs a mission with a 'scene'"))
    try:
        from ..scene import load_scene
        from ..sim import make_backend
    except ImportError as exc:
        print(f"reparto: the simulated world is not available yet ({exc})", file=sys.stderr)
        return 3
    scene = load_scene(find_scene(mission.scene, mission.path))
    if isinstance(start, str) and start != "random" and start not in scene.locations:
        where = ("--start", 1, 1) if args.start is not None else (mission.path, mission.world_loc.line, mission.world_loc.col)
        raise InputError(Diagnostic(*where, f"unknown start '{start}'",
                                    f"a location of scene '{scene.name}' ({', '.join(sorted(scene.locations))}), "
                                    "'random', or x,y,yaw"))
    world_options = {k: v for k, v in mission.world.items() if k != "start"}
    backend = make_backend(scene, seed=args.seed, start=start, **world_options)
    if hasattr(backend, "warm_up_renderer"):
        backend.warm_up_renderer()  # compile render pipelines now, not at the first camera frame
    startup_s = time.monotonic() - _T0
    recorder, log_path = None, None
    if not args.no_log:
        from ..log import ProcessRecorder

        log_path = Path(args.log) if args.log else default_log_path(mission)
        log_path.parent.mkdir(parents=True, exist_ok=True)
        recorder = ProcessRecorder(str(log_path), _metadata(mission, args, scene), site=backend.world.site())
    progress = TerminalProgress() if sys.stderr.isatty() and not args.quiet else None
    runner = Runner(mission, installed(), backend, seed=args.seed, time_limit_s=args.time_limit,
                    recorder=recorder, progress=progress, realtime=args.realtime)
    outcome = runner.run(handle_signals=True)
    if progress:
        progress.done()
    report_path = _write_report(log_path) if log_path and not args.no_report else None
    _print_outcome(outcome, mission, log_path, report_path, args.json, startup_s)
    return outcome.exit_code


def _metadata(mission: Mission, args, scene) -> dict[str, str]:
    from importlib.metadata import version

    versions = {}
    for dist in ("reparto", "py_trees", "sapien", "numpy", "mcap"):
        try:
            versions[dist] = version(dist)
        except Exception:  # noqa: BLE001
            versions[dist] = "unknown"
    return {"mission_name": mission.name, "mission_path": mission.path, "mission_text": mission.text,
            "scene": str(scene.path), "seed": str(args.seed),
            "overrides": json.dumps({k: v for k, v in mission.blackboard.items()}, default=str),
            "command_line": shlex.join(["reparto"] + sys.argv[1:]), "versions": json.dumps(versions)}


def _write_report(log_path: Path) -> Path | None:
    from ..log import LogReader
    from ..log.report import build_report

    out = log_path.with_name("report.html")
    out.write_text(build_report(LogReader(str(log_path)), "html"), encoding="utf-8")
    return out


def _print_outcome(outcome: Outcome, mission: Mission, log_path, report_path, as_json: bool,
                   startup_s: float) -> None:
    if as_json:
        d = outcome.as_dict() | {"log": str(log_path) if log_path else None, "startup_s": round(startup_s, 2),
                                 "report": str(report_path) if report_path else None}
        print(json.dumps(d, indent=2))
        return
    rtf = outcome.sim_time_s / outcome.wall_time_s if outcome.wall_time_s > 0 else float("inf")
    print(f"mission '{mission.name}': {outcome.status}" + (f" ({outcome.reason})" if outcome.reason else ""))
    print(f"  mission time {outcome.sim_time_s:.1f} s, wall time {outcome.wall_time_s:.1f} s "
          f"({rtf:.1f}x real time), {outcome.ticks} ticks; start-up {startup_s:.1f} s")
    for depth, entry in enumerate(outcome.failure_chain):
        print("  " + "  " * depth + f"x {entry['name']} [{entry['kind']}]: {entry['feedback']}")
    if log_path:
        print(f"  log:    {log_path}")
    if report_path:
        print(f"  report: {report_path}")
