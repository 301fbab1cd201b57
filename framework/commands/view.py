"""``reparto view LOG``: the tree and the robot side by side in a browser."""

from __future__ import annotations

import sys

from ..errors import Diagnostic, InputError


def add_parser(sub) -> None:
    p = sub.add_parser(
        "view",
        help="show a log in the browser: tree, blackboard, map, camera, timeline",
        description="Serve a page that shows a log at any tick (see docs/viewer.md). Stop with Ctrl-C.",
    )
    p.add_argument("log", metavar="LOG", help="a log.mcap (or the run folder holding one)")
    add_server_arguments(p)
    p.set_defaults(func=run)


def add_server_arguments(p) -> None:
    """--port, --host, --no-browser (shared with ``reparto run --view``)."""
    from ..view import DEFAULT_HOST, DEFAULT_PORT

    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        metavar="N",
        help=f"port to serve on (default {DEFAULT_PORT}; 0 picks a free one)",
    )
    p.add_argument(
        "--host",
        default=DEFAULT_HOST,
        help=f"address to listen on (default {DEFAULT_HOST}, this machine only; "
        "another address exposes the log to the network)",
    )
    p.add_argument("--no-browser", action="store_true", help="do not open a web browser")


def start_server(source, args):
    """Start serving ``source``; a port that cannot be bound is bad input
    (one line, exit 2)."""
    from ..view.server import ViewServer

    _check_port(args)
    server = ViewServer(source, args.host, args.port)
    try:
        url = server.start()
    except OSError as exc:
        raise _listen_error(exc, args) from None
    announce(url, args)
    return server


def _check_port(args) -> None:
    if not 0 <= args.port <= 65535:
        raise InputError(Diagnostic("--port", 1, 1, f"port must be 0..65535, got {args.port}"))


def _listen_error(exc: OSError, args) -> InputError:
    """An address that cannot be bound, as one line naming it."""
    reason = "already in use" if getattr(exc, "errno", None) in (98, 48, 10048) else (exc.strerror or str(exc))
    return InputError(
        Diagnostic(
            "--port",
            1,
            1,
            f"cannot listen on {args.host}:{args.port}: {reason}",
            "pick another with --port N (0: any free port)",
        )
    )


def announce(url: str, args) -> None:
    """The URL printed (a warning when it is not loopback), the browser opened unless ``--no-browser``."""
    print(f"viewer: {url}", flush=True, file=_stream(args))
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"viewer: warning: listening on {args.host}: whoever can reach it can read this run "
            "(mission, map, camera frames)",
            file=sys.stderr,
        )
    if not args.no_browser:
        _open_browser(url)


def _stream(args):
    """Where the viewer's lines go: stdout, but stderr under ``--json`` (stdout is the JSON)."""
    return sys.stderr if getattr(args, "json", False) else sys.stdout


def _open_browser(url: str) -> None:
    """The default browser, when this machine has a desktop: without one,
    Python's webbrowser would start a text browser in this very terminal."""
    import os
    import webbrowser

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return
    try:
        webbrowser.open(url)
    except Exception:  # noqa: BLE001 - no browser is fine: the URL is printed
        pass


def wait_for_ctrl_c(server) -> int:
    """Serve until SIGINT (Ctrl-C) or SIGTERM, then stop the server cleanly
    (set here: a shell starts background jobs with SIGINT ignored). Returns
    the exit code serving earned: 3 when the viewer failed (it said why when
    it did), else 0."""
    from ..interrupt import until_interrupted

    with until_interrupted():
        try:
            while server._thread.is_alive():
                server._thread.join(3600)
        finally:
            server.stop()
    return 3 if server.failure is not None else 0


class LiveView:
    """``reparto run --view``: the live page, served by the log writer's
    process (``process``, a :class:`~reparto.framework.log.process.LogProcess`:
    see :mod:`reparto.framework.view.served`), listening before the world is
    built; after the run, the written log, until Ctrl-C."""

    def __init__(self, mission_name: str, args, process):
        from ..view.live import CPU_BUDGET

        self.stream = _stream(args)
        self.process = process
        _check_port(args)
        # the mission takes every core it can at --speed max: the page gets what the budget allows
        budget = CPU_BUDGET if args.speed == "max" else None
        try:
            self.url = process.serve(args.host, args.port, mission_name, budget)
        except OSError as exc:
            raise _listen_error(exc, args) from None
        announce(self.url, args)

    def after_run(self) -> int:
        """The process serves the written log (seekable through its index)
        until Ctrl-C; returns 3 when the viewer failed, else 0."""
        self.process.answer(120)  # ("switched",): the written log is served from now on
        return self.process.wait_for_ctrl_c(
            lambda: print(f"viewer: {self.url} (Ctrl-C to stop)", flush=True, file=self.stream)
        )


def parse_speed(text: str | None) -> float | None:
    """``--speed``: a positive multiple of real time, or ``max`` (None: unpaced)."""
    if text is None or text == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise InputError(Diagnostic("--speed", 1, 1, f"expected a positive number or 'max', got {text!r}"))
    return value


def run(args) -> int:
    from ..view.logsource import LogSource

    source = LogSource(args.log)
    for warning in source.reader.warnings:
        print(warning, file=sys.stderr)
    server = start_server(source, args)
    print("  serving until Ctrl-C", flush=True)
    code = wait_for_ctrl_c(server)
    source.close()
    return code
