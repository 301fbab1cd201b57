"""``reparto run MISSION``: validate, build, tick against the world, log."""

from __future__ import annotations

import json
import os
import shlex
import sys
import time
from pathlib import Path

from .. import arguments
from ..errors import Diagnostic, InputError
from ..mission import Mission
from ..observer import TickObserver
from ..runner import Outcome
from ..terminal import printable
from ..yamlsrc import parse_yaml
from .view import LiveView, add_server_arguments, parse_speed

FOXGLOVE_PORT = 8765
"""Foxglove's default WebSocket port (``--foxglove`` without a value)."""

_T0 = time.monotonic()  # import time of the CLI: start-up is measured from here where /proc is missing


def process_age_s() -> float:
    """Seconds since this process started (Linux: from /proc, so the
    interpreter's own start and the imports count), else since the CLI's import."""
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            start_ticks = int(f.read().rpartition(")")[2].split()[19])
        return time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return time.monotonic() - _T0


class FirstTick(TickObserver):
    """Notes the process's age when the first tick has been ticked: the
    start-up a user waits for (imports, validation, world, log)."""

    needs_telemetry = False

    def __init__(self):
        self.age_s: float | None = None

    def on_tick(self, record, telemetry, blackboard) -> None:
        if self.age_s is None:
            self.age_s = process_age_s()


def add_parser(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run a mission against the simulated robot",
        description="Validate and run a mission; exit 0 if it succeeds, 1 if it fails.",
    )
    p.add_argument("mission", metavar="MISSION", help="mission YAML file, or the name of a shipped mission")
    p.add_argument("--seed", type=arguments.seed, default=0, help="random seed of the run (default 0)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a blackboard parameter (repeatable); VALUE is YAML",
    )
    p.add_argument(
        "--start",
        type=arguments.start,
        help="start pose: a location name, 'random', or x,y,yaw (overrides the mission)",
    )
    p.add_argument("--log", metavar="PATH", help="MCAP log path (default runs/<time>-<mission>/log.mcap)")
    p.add_argument("--no-log", action="store_true", help="do not write a log")
    p.add_argument("--force", action="store_true", help="overwrite an existing Reparto log at --log")
    p.add_argument("--no-report", action="store_true", help="do not write LOG.report.html next to the log")
    p.add_argument("--realtime", action="store_true", help="pace mission time to the wall clock (= --speed 1)")
    p.add_argument(
        "--speed", metavar="X", help="pace mission time at X times real time, or 'max' (default: max; with --view: 1)"
    )
    p.add_argument(
        "--view",
        action="store_true",
        help="show the run live in the browser (docs/viewer.md); the page stays up on the written log until Ctrl-C",
    )
    add_server_arguments(p)
    p.add_argument(
        "--time-limit", type=arguments.time_limit, metavar="SECONDS", help="mission time limit (overrides the mission)"
    )
    p.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=FOXGLOVE_PORT,
        metavar="PORT",
        help="serve the log's channels live over the Foxglove WebSocket protocol while running, "
        f"on PORT (default {FOXGLOVE_PORT}; 0 picks a free one) at --host",
    )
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


def run(args) -> int:
    from ..launch import start_log_process

    if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
        raise InputError(Diagnostic("--foxglove", 1, 1, f"port must be 0..65535, got {args.foxglove}"))
    # the log writer's process imports on the other core while this one validates and builds the world;
    # with --view it serves the live page too (with --no-log, only that)
    writer = None if args.no_log and not args.view else start_log_process()
    try:
        return _run(args, writer)
    finally:
        if writer is not None:
            writer.discard()  # ended already when the run opened its log


def _run(args, writer) -> int:
    from ..launch import prepare

    try:
        mission_run = prepare(args.mission, seed=args.seed, overrides=parse_sets(args.set), start=args.start)
    except ImportError as exc:
        print(f"reparto: the simulated world is not available yet ({exc})", file=sys.stderr)
        return 3
    mission = mission_run.mission
    log_path = None
    if not args.no_log:  # checked before start-up: a bad path is one line now, not a dead writer later
        from ..log.paths import check_log_path, default_log_path

        log_path = check_log_path(args.log, force=args.force) if args.log else default_log_path(mission.name)
    speed = parse_speed(args.speed) if args.speed is not None else (1.0 if args.view or args.realtime else None)
    view = LiveView(mission.name, args, writer) if args.view else None  # a busy port fails before the world is built
    # the renderer is not warmed: the mission's first camera frame compiles it (docs/architecture.md)
    backend = mission_run.make_backend(warm_renderer=False)
    first_tick = FirstTick()
    observers: list[TickObserver] = [first_tick]
    if sys.stderr.isatty() and not args.quiet and not args.json:
        from ..progress import RichProgress

        observers.append(RichProgress())
    if args.foxglove is not None:
        observers.append(_live_feed(args, mission_run, backend))
    outcome = mission_run.run(
        backend=backend,
        log=log_path,
        command_line=shlex.join(["reparto"] + sys.argv[1:]),
        time_limit_s=args.time_limit,
        observers=observers,
        realtime=speed or False,
        handle_signals=True,
        log_process=writer,
    )
    report_path = _write_report(log_path) if log_path and not args.no_report else None
    startup_s = first_tick.age_s if first_tick.age_s is not None else process_age_s()
    _print_outcome(
        outcome, mission, log_path, report_path, args.json, startup_s, getattr(backend, "first_frame_s", None)
    )
    if view is not None:  # a viewer that failed after the run still makes it an error (exit 3)
        return max(outcome.exit_code, view.after_run())
    return outcome.exit_code


def _live_feed(args, mission_run, backend):
    """The ``--foxglove`` observer, listening before the first tick."""
    from ..launch import log_world
    from ..log.live import FoxgloveLive

    try:
        live = FoxgloveLive(
            backend.world.site(), **log_world(mission_run.scene, backend), host=args.host, port=args.foxglove
        )
    except Exception as exc:  # noqa: BLE001 - address in use, bad host: one line, exit 2
        raise InputError(
            Diagnostic("--foxglove", 1, 1, f"cannot serve Foxglove on {args.host}:{args.foxglove}: {exc}")
        ) from None
    print(
        f"foxglove: live at {live.url} (Foxglove: Open connection -> Foxglove WebSocket)", file=sys.stderr, flush=True
    )
    return live


def _write_report(log_path: Path) -> Path | None:
    """The HTML report beside the log, named after it; a log that cannot be
    read back (the writer failed) gets a warning instead of a report."""
    from ..log import LogReader
    from ..log.paths import report_path_for
    from ..log.report import build_report

    out = report_path_for(log_path)
    try:
        with LogReader(str(log_path)) as log:
            text = build_report(log, "html")
        out.write_text(text, encoding="utf-8", errors="backslashreplace")
    except (InputError, OSError) as e:
        if isinstance(e, OSError) and out.exists():
            out.unlink()  # a report cut short by a full disk is no report
        why = f"{e.strerror.lower()} writing {out}" if isinstance(e, OSError) and e.strerror else str(e)
        print(printable(f"reparto: warning: report not written: {why}"), file=sys.stderr)
        return None
    return out


def _print_outcome(
    outcome: Outcome,
    mission: Mission,
    log_path,
    report_path,
    as_json: bool,
    startup_s: float,
    first_frame_s: float | None = None,
) -> None:
    """``startup_s``: process start to the first tick; ``first_frame_s``: the
    renderer's first frame, paid inside the mission's wall time."""
    if as_json:
        d = outcome.as_dict() | {
            "log": str(log_path) if log_path else None,
            "startup_s": round(startup_s, 2),
            "first_frame_s": None if first_frame_s is None else round(first_frame_s, 2),
            "report": str(report_path) if report_path else None,
        }
        print(json.dumps(d, indent=2))
        return
    rtf = outcome.sim_time_s / outcome.wall_time_s if outcome.wall_time_s > 0 else float("inf")
    print(printable(f"mission '{mission.name}': {outcome.status}" + (f" ({outcome.reason})" if outcome.reason else "")))
    print(
        f"  mission time {outcome.sim_time_s:.1f} s, wall time {outcome.wall_time_s:.1f} s "
        f"({rtf:.1f}x real time), {outcome.ticks} ticks; start-up {startup_s:.1f} s"
    )
    if first_frame_s is not None:
        print(f"  the renderer's first frame took {first_frame_s:.1f} s of the wall time (pipelines compiled)")
    for depth, entry in enumerate(outcome.failure_chain):
        print(printable("  " + "  " * depth + f"x {entry['name']} [{entry['kind']}]: {entry['feedback']}"))
    if log_path:
        print(printable(f"  log:    {log_path}"))
    if report_path:
        print(printable(f"  report: {report_path}"))
