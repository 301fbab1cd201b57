"""``reparto replay LOG``: the tree at a moment of a recorded run, or its timeline."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys

from ..errors import Diagnostic, InputError, UsageError
from ..terminal import printable


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "replay",
        help="show the tree of a recorded run at a moment, or its status timeline",
        description="Print the behaviour tree as it was at one tick of a log (status glyphs as py_trees' "
        "display, feedback, and the blackboard then), or every status transition. "
        "Without --at/--tick/--timeline: the last tick. Needs no simulator.",
    )
    p.add_argument("log", help="the run's log.mcap (or its run folder)")
    when = p.add_mutually_exclusive_group()
    when.add_argument("--at", type=finite_seconds, metavar="SECONDS", help="sim time since mission start")
    when.add_argument("--tick", type=int, metavar="N", help="tick number")
    when.add_argument("--timeline", action="store_true", help="every status transition in order")
    p.add_argument("--node", metavar="NAME", help="with --timeline: only this node's transitions")
    p.add_argument("--no-blackboard", action="store_true", help="do not print the blackboard")
    p.add_argument("--ascii", action="store_true", help="ASCII glyphs even on a unicode terminal")
    p.add_argument("--json", action="store_true", help="print the tick (or the timeline) as JSON (docs/cli.md)")
    p.set_defaults(func=run)
    return p


def finite_seconds(text: str) -> float:
    """``--at``: a finite number of seconds (nan and inf are no time)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not math.isfinite(value) or abs(value) > 1e9:
        raise argparse.ArgumentTypeError(f"expected a finite time in seconds, got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    from ..log.reader import LogReader, damage_as_input_error

    with LogReader(args.log) as log:
        try:
            with damage_as_input_error(log.path):
                return _replay(args, log)
        finally:  # last: reading may have met damage on the way
            for w in log.warnings:
                print(printable(w), file=sys.stderr)


def _replay(args: argparse.Namespace, log) -> int:
    from ..log.replay import render_blackboard, render_timeline, render_tree, symbols, transitions

    out = sys.stdout
    syms = symbols(unicode=False if args.ascii else None, color=out.isatty())
    if args.node and not args.timeline:
        raise InputError(Diagnostic(args.log, 1, 1, "--node only goes with --timeline"))
    if args.timeline:
        nodes = log.structure_at()
        items = transitions(nodes, log.ticks())
        if args.node:
            names = {n.name for n in nodes}
            if args.node not in names:
                raise InputError(
                    Diagnostic(
                        args.log,
                        1,
                        1,
                        f"no node named {args.node!r} in this log",
                        hint="nodes: " + ", ".join(sorted(names)),
                    )
                )
            items = [t for t in items if t.name == args.node]
        if args.json:
            print(
                json.dumps({"log": str(args.log), "transitions": [dataclasses.asdict(t) for t in items]}, indent=2),
                file=out,
            )
        else:
            print(render_timeline(items, syms), file=out)
        return 0
    if args.tick is not None:
        tick = log.tick(args.tick)
    elif args.at is not None:
        tick = _tick_at(log, args.at)
    else:
        last = log.last_tick()
        if last is None:
            raise InputError(Diagnostic(args.log, 1, 1, "log holds no ticks (truncated before the first chunk?)"))
        tick = log.tick(last)
    nodes = log.structure_at(tick.t_s)
    if args.json:
        text = json.dumps(
            tick_json(nodes, tick, None if args.no_blackboard else log.blackboard_at(tick.t_s)),
            indent=2,
            default=json_value,
        )
    else:
        lines = [
            printable(f"tick {tick.tick} at {tick.t_s:.3f} s: root {tick.root_status}"),
            render_tree(nodes, tick, syms),
        ]
        lines += [printable(f"[{m.level}] {m.source}: {m.text}", multiline=True) for m in tick.messages]
        if not args.no_blackboard:
            lines += ["\nblackboard:", render_blackboard(log.blackboard_at(tick.t_s))]
        text = "\n".join(lines)
    if args.at is not None:  # after reading the tick: damage in it is reported first
        _check_at_in_log(log, args.at, tick)
    print(text, file=out)
    return 0


def _tick_at(log, at_s: float):
    """The tick shown by ``--at``: the last one at or before ``at_s``; a
    moment outside the log is an error, not its last (or first) tick. (In a
    damaged log, which warns, where it ends is not known for sure: the
    nearest tick read is shown, with the warnings.)"""
    if at_s < 0:
        raise UsageError(f"--at {at_s:g} s is before the mission's start (0 s)")
    return log.tick_at(at_s)


def _check_at_in_log(log, at_s: float, tick) -> None:
    """``--at`` after the log's last tick is an error, not that tick."""
    if at_s > tick.t_s and not log.warnings and tick.tick == log.last_tick():
        raise UsageError(
            f"--at {at_s:g} s is after the log's end", f"its last tick, {tick.tick}, is at {tick.t_s:.3f} s"
        )


def tick_json(nodes, tick, blackboard) -> dict:
    """``replay --json``: one tick, every node in pre-order with its status
    at that tick (``null`` when the tick did not visit it)."""
    visited = {v.id: v for v in tick.nodes}
    return {
        "tick": tick.tick,
        "t_s": tick.t_s,
        "root_status": tick.root_status,
        "nodes": [
            {
                "id": n.id,
                "name": n.name,
                "kind": n.kind,
                "skill": n.skill,
                "parent": n.parent,
                "status": visited[n.id].status if n.id in visited else None,
                "feedback": visited[n.id].feedback if n.id in visited else None,
            }
            for n in nodes
        ],
        "messages": [{"level": m.level, "source": m.source, "text": m.text} for m in tick.messages],
        "blackboard": blackboard,
    }


def json_value(v):
    """JSON for what the blackboard holds: arrays as lists, dataclasses
    (poses) as objects, anything else as its text."""
    if hasattr(v, "tolist"):
        return v.tolist()
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return dataclasses.asdict(v)
    if isinstance(v, tuple) and hasattr(v, "_asdict"):
        return v._asdict()
    return str(v)
