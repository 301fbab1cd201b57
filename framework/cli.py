"""``reparto``: the command line.

Every module in :mod:`reparto.framework.commands` contributes one
subcommand through ``add_parser(subparsers)``; its handler returns the exit
code. Bad input is printed as ``path:line:col: error: ...`` lines, never as
a traceback (set ``REPARTO_DEBUG=1`` to see tracebacks of internal errors).

Exit codes (the one list; docs/missions.md repeats it):

* 0 -- success: the mission succeeded, the command did its work (also when
  the reader of its output went away: ``reparto skills | head -1``);
* 1 -- the mission did not succeed: FAILURE, TIMEOUT (mission time limit),
  INTERRUPTED (SIGINT/SIGTERM, Ctrl-C during start-up);
* 2 -- invalid input, before anything ran: a mission, scene, log, CLI
  argument, or a log path that cannot be written;
* 3 -- ERROR: the run could not be carried out truthfully (the log could not
  be written: ``log: no space left on device writing PATH``; a skill raised
  SystemExit) or an internal error.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import select
import signal
import sys
import traceback

from . import commands
from .errors import InputError, LogWriteError, UsageError
from .terminal import printable

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments as one line and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="reparto", description="Behaviour-tree missions for a mobile manipulator.")
    parser.add_argument("--version", action="version", version=f"reparto {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "add_parser"):
            module.add_parser(sub)
    return parser


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("reparto")
    except Exception:  # noqa: BLE001
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_INPUT
    prog = f"reparto {args.command}"
    try:
        return int(args.func(args))
    except InputError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        return EXIT_INPUT
    except UsageError as exc:
        print(f"{prog}: error: {exc} (see '{prog} --help')", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:  # Ctrl-C before the mission's first tick (during start-up)
        print(f"{prog}: interrupted", file=sys.stderr)
        if "sapien" in sys.modules:  # a half-built world's teardown can segfault in lavapipe: skip it
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(EXIT_FAILED)
        return EXIT_FAILED
    except BrokenPipeError as exc:  # the reader of stdout went away, or a real failure
        if _stdout_broken():
            return EXIT_OK
        print(printable(f"{prog}: internal error: {type(exc).__name__}: {exc}"), file=sys.stderr)
        return EXIT_INTERNAL
    except LogWriteError as exc:
        print(printable(f"{prog}: {exc}"), file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as exc:  # noqa: BLE001 - the last line of defence
        if os.environ.get("REPARTO_DEBUG"):
            traceback.print_exc()
        print(
            printable(f"{prog}: internal error: {type(exc).__name__}: {exc} (REPARTO_DEBUG=1 shows the traceback)"),
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def _stdout_broken() -> bool:
    """Whether stdout is a pipe whose reader has gone (then, like ``git log |
    head``, that is no failure; output goes nowhere from now on)."""
    try:
        fd = sys.stdout.fileno()
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        broken = any(ev & (select.POLLERR | select.POLLHUP) for _fd, ev in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return False
    if broken:
        os.dup2(os.open(os.devnull, os.O_WRONLY), fd)
    return broken


def program() -> int:
    """The ``reparto`` program: :func:`main`, then a Ctrl-C that arrives once
    the outcome is printed (during the simulator's teardown) is ignored, so it
    cannot turn the reported exit code into death by SIGINT."""
    code = main()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code


if __name__ == "__main__":
    sys.exit(program())
