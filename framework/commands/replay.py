"""``reparto replay LOG``: the tree at a moment of a recorded run, or its timeline."""

from __future__ import annotations

import argparse
import math
import sys

from ..errors import Diagnostic, InputError
from ..terminal import printable


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "replay", help="show the tree of a recorded run at a moment, or its status timeline",
        description="Print the behaviour tree as it was at one tick of a log (status glyphs as py_trees' "
                    "display, feedback, and the blackboard then), or every status transition. "
                    "Without --at/--tick/--timeline: the last tick. Needs no simulator.")
    p.add_argument("log", help="the run's log.mcap (or its run folder)")
    when = p.add_mutually_exclusive_group()
    when.add_argument("--at", type=finite_seconds, metavar="SECONDS", help="sim time since mission start")
    when.add_argument("--tick", type=int, metavar="N", help="tick number")
    when.add_argument("--timeline", action="store_true", help="every status transition in order")
    p.add_argument("--node", metavar="NAME", help="with --timeline: only this node's transitions")
    p.add_argument("--no-blackboard", action="store_true", help="do not print the blackboard")
    p.add_argument("--ascii", action="store_true", help="ASCII glyphs even on a unicode terminal")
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
                raise InputError(Diagnostic(args.log, 1, 1, f"no node named {args.node!r} in this log",
                                            hint="nodes: " + ", ".join(sorted(names))))
            items = [t for t in items if t.name == args.node]
        print(render_timeline(items, syms), file=out)
        return 0
    if args.tick is not None:
        tick = log.tick(args.tick)
    elif args.at is not None:
        tick = log.tick_at(args.at)
    else:
        last = log.last_tick()
        if last is None:
            raise InputError(Diagnostic(args.log, 1, 1, "log holds no ticks (truncated before the first chunk?)"))
        tick = log.tick(last)
    nodes = log.structure_at(tick.t_s)
    print(printable(f"tick {tick.tick} at {tick.t_s:.3f} s: root {tick.root_status}"), file=out)
    print(render_tree(nodes, tick, syms), file=out)
    for m in tick.messages:
        print(printable(f"[{m.level}] {m.source}: {m.text}", multiline=True), file=out)
    if not args.no_blackboard:
        print("\nblackboard:", file=out)
        print(render_blackboard(log.blackboard_at(tick.t_s)), file=out)
    return 0
