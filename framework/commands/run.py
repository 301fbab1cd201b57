"""``reparto run MISSION``: validate, build, tick against the world, log."""

from __future__ import annotations

import json
import shlex
import sys
import time
from pathlib import Path

from ..errors import Diagnostic, InputError
from ..mission import Mission
from ..observer import TickObserver
from ..runner import Outcome
from ..terminal import printable
from ..yamlsrc import parse_yaml
from .view import LiveView, add_server_arguments, parse_speed

FOXGLOVE_PORT = 8765
"""Foxglove's default WebSocket port (``--foxglove`` without a value)."""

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
    p.add_argument("--force", action="store_true", help="overwrite an existing Reparto log at --log")
    p.add_argument("--no-report", action="store_true", help="do not write LOG.report.html next to the log")
    p.add_argument("--realtime", action="store_true", help="pace mission time to the wall clock (= --speed 1)")
    p.add_argument("--speed", metavar="X", help="pace mission time at X times real time, or 'max' "
                   "(default: max; with --view: 1)")
    p.add_argument("--view", action="store_true", help="show the run live in the browser (docs/viewer.md); "
                   "the page stays up on the written log until Ctrl-C")
    add_server_arguments(p)
    p.add_argument("--time-limit", type=float, metavar="SECONDS", help="mission time limit (overrides the mission)")
    p.add_argument("--foxglove", nargs="?", type=int, const=FOXGLOVE_PORT, metavar="PORT",
                   help="serve the log's channels live over the Foxglove WebSocket protocol while running, "
                        f"on PORT (default {FOXGLOVE_PORT}; 0 picks a free one) at --host")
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


class TerminalProgress(TickObserver):
    """One self-rewriting status line on a terminal, at most 10 updates/s:
    mission time, tick, and the running leaf with its feedback."""

    needs_telemetry = False

    def __init__(self, stream=sys.stderr):
        self.stream, self.last = stream, 0.0
        self.names: dict[int, str] = {}

    def on_structure(self, nodes, t_s: float) -> None:
        self.names = {n.id: n.name for n in nodes}

    def on_tick(self, record, telemetry, blackboard) -> None:
        now = time.monotonic()
        if now - self.last < 0.1:
            return
        self.last = now
        leaf, feedback = running_leaf(record)
        line = printable(f"t={record.t_s:7.1f}s  tick {record.tick:6d}  {self.names.get(leaf, '')}: {feedback}")
        self.stream.write("\r" + line[:110].ljust(110))
        self.stream.flush()

    def on_close(self, outcome) -> None:
        self.stream.write("\n")


def running_leaf(record) -> tuple[int | None, str]:
    """The first running node of a tick that finished its tick first: a
    node finishes after its children, so that is the deepest running one
    (the first running branch's leaf). ``(node id, feedback)``."""
    for node in record.nodes:
        if node.status == "RUNNING":
            return node.id, node.feedback
    return None, ""


def run(args) -> int:
    from ..launch import prepare

    if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
        raise InputError(Diagnostic("--foxglove", 1, 1, f"port must be 0..65535, got {args.foxglove}"))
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
    view = LiveView(mission.name, args) if args.view else None  # a busy port fails before the world is built
    backend = mission_run.make_backend()
    startup_s = time.monotonic() - _T0
    observers = [TerminalProgress()] if sys.stderr.isatty() and not args.quiet else []
    if view is not None:
        view.feed.site = backend.world.site()
        observers.append(view.feed)
    if args.foxglove is not None:
        observers.append(_live_feed(args, mission_run, backend))
    outcome = mission_run.run(backend=backend, log=log_path, command_line=shlex.join(["reparto"] + sys.argv[1:]),
                              time_limit_s=args.time_limit, observers=observers, realtime=speed or False,
                              handle_signals=True)
    report_path = _write_report(log_path) if log_path and not args.no_report else None
    _print_outcome(outcome, mission, log_path, report_path, args.json, startup_s)
    if view is not None:
        view.after_run(log_path)
    return outcome.exit_code


def _live_feed(args, mission_run, backend):
    """The ``--foxglove`` observer, listening before the first tick."""
    from ..launch import log_world
    from ..log.live import FoxgloveLive

    try:
        live = FoxgloveLive(backend.world.site(), **log_world(mission_run.scene, backend), host=args.host,
                            port=args.foxglove)
    except Exception as exc:  # noqa: BLE001 - address in use, bad host: one line, exit 2
        raise InputError(Diagnostic("--foxglove", 1, 1, f"cannot serve Foxglove on {args.host}:{args.foxglove}: {exc}")) from None
    print(f"foxglove: live at {live.url} (Foxglove: Open connection -> Foxglove WebSocket)", file=sys.stderr, flush=True)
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


def _print_outcome(outcome: Outcome, mission: Mission, log_path, report_path, as_json: bool,
                   startup_s: float) -> None:
    if as_json:
        d = outcome.as_dict() | {"log": str(log_path) if log_path else None, "startup_s": round(startup_s, 2),
                                 "report": str(report_path) if report_path else None}
        print(json.dumps(d, indent=2))
        return
    rtf = outcome.sim_time_s / outcome.wall_time_s if outcome.wall_time_s > 0 else float("inf")
    print(printable(f"mission '{mission.name}': {outcome.status}" + (f" ({outcome.reason})" if outcome.reason else "")))
    print(f"  mission time {outcome.sim_time_s:.1f} s, wall time {outcome.wall_time_s:.1f} s "
          f"({rtf:.1f}x real time), {outcome.ticks} ticks; start-up {startup_s:.1f} s")
    for depth, entry in enumerate(outcome.failure_chain):
        print(printable("  " + "  " * depth + f"x {entry['name']} [{entry['kind']}]: {entry['feedback']}"))
    if log_path:
        print(printable(f"  log:    {log_path}"))
    if report_path:
        print(printable(f"  report: {report_path}"))
