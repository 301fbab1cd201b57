"""The recorder in a child process: logging off the tick's critical path.

A recorder has two halves (:mod:`.recorder`): the *selection* of what a tick
writes (cheap, needs the whole tick) and the *encoding* into Foxglove
messages and MCAP records (~0.3-0.4 ms of Python a tick here, holding the
GIL, so a thread cannot take it off the tick). :class:`ProcessRecorder` has
the interface of :class:`~reparto.framework.log.recorder.McapRecorder`; it
selects on the mission's thread and pickles only the selection
(:class:`~.selection.LoggedTick`, about 1 kB a tick: no particle arrays, no
unchanged scans; pickled with :mod:`.wire`'s cheap reducers, and
:data:`SEND_EVERY_TICKS` ticks a write) down a pipe to a child process (on
the other core, at nice 10) that encodes and writes it. The halves are the in-process
recorder's, so the file is byte-identical. ``bench/mission.py`` measures
the difference (``log.overhead_fraction``).

The child ignores SIGINT/SIGTERM (the parent stops the mission and closes
the log); if the parent dies, even by SIGKILL, the child reads end-of-file
and finalizes the log with outcome INTERRUPTED, so a killed run leaves a
complete, indexed file (without the at most ``SEND_EVERY_TICKS - 1`` ticks
not yet sent).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..errors import LogWriteError
from ..observer import TickObserver
from ..ticks import LogMessage, NodeInfo, Telemetry, TickRecord
from ..world import SiteInfo
from . import wire
from .selection import LoggedTick, TickSelector
from .values import repr_value

_SELECT_OPTIONS = ("particles_hz", "max_particles", "tf_hz", "snapshot_period_s")

SEND_EVERY_TICKS = 20
"""Selected ticks go to the log process this many at a time (one pickle,
one write to the pipe, one wake-up of the child): a killed mission process
loses at most the last ``SEND_EVERY_TICKS - 1`` ticks (~1 s at 20 Hz); the
log is finalized all the same. Twenty rather than five cut the recorder's
CPU on the tick by ~15-20 % in the mission (side by side, bench/mission.py's
``log.tick_cpu_s``): a write to the pipe and the wake-up it makes cost more
in the mission than the pickling of a tick."""


def _picklable_values(values: Mapping[str, Any] | None, notes: list, warned: set[str]) -> dict[str, Any] | None:
    if values is None:
        return None
    out = {}
    for key, value in values.items():
        try:
            wire.dumps(value)
            out[key] = value
        except Exception as exc:  # noqa: BLE001
            out[key] = repr_value(value)
            if key not in warned:
                warned.add(key)
                text = (
                    f"blackboard '{key}' ({type(value).__name__}) cannot be sent to the log writer "
                    f"({type(exc).__name__}: {exc}); logged as its repr"
                )
                notes.append(LogMessage("WARNING", "log", text))
                print(f"reparto: warning: {text}", file=sys.stderr)
    return out


class _Stop(Exception):
    """The log process cannot go on (it has said why)."""


def _serve(conn) -> None:
    """The log process: its imports first, then it waits for ``("open",
    path, metadata, site, options)`` (the parent builds its world
    meanwhile); a parent that gives up before (end-of-file) leaves no file.
    With ``("serve", host, port, mission, cpu_budget)`` first, it serves
    the live page too (:mod:`reparto.framework.view.served`), and after the
    log the written log, until ``("stop",)`` or end of file. ``path`` None:
    serving only, no file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    os.nice(10)  # the mission first: the log uses what the tick leaves of the cores
    from .recorder import LogWriter  # noqa: F401 - imported now, while the parent builds its world

    view = None
    try:
        view, (_open, path, metadata, site, options) = _opening(conn)
        sink = _open_log(conn, path, metadata, site, options)
    except (_Stop, EOFError, OSError):
        if view is not None:
            view.stop()
        conn.close()
        return
    if view is not None:
        view.watch(path, site, options)
    conn.send("ready")
    _Session(conn, path, sink, view).run()


def _opening(conn):
    """(the served view or None, the ``open`` message): the view first if asked."""
    msg = conn.recv()
    view = None
    if msg[0] == "serve":
        from ..view.served import ServedView

        view = ServedView(msg[3], msg[4])
        answer = view.start(msg[1], msg[2])
        conn.send(answer)
        if answer[0] != "serving":
            raise _Stop
        try:
            msg = conn.recv()
        except EOFError:
            view.stop()
            raise
    return view, msg


def _open_log(conn, path, metadata, site, options):
    """The log's writer (None: no file), or ``_Stop`` once the parent is told why not."""
    from ..errors import describe_write_error
    from .recorder import LogWriter

    if path is None:
        return None
    try:
        return LogWriter(path, metadata, site, defer_world=True, **options)
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        conn.send(("error", describe_write_error(exc, path)))
        raise _Stop from None


class _Session:
    """The log process's run: ticks written (and kept for the page), the
    log finished, its last word to the parent; then, when it serves, the
    written log served until the parent says stop."""

    def __init__(self, conn, path: str | None, sink, view):
        self.conn, self.path, self.sink, self.view = conn, path, sink, view
        self.outcome: dict = {"status": "INTERRUPTED", "reason": "the process that ran the mission died"}
        self.error: str | None = None
        self.parent_alive = True

    def run(self) -> None:
        try:
            if self.sink is not None:
                self._guarded(self.sink.write_world)  # a bad URDF, a full disk: the run is an error
            while self.error is None:
                try:
                    msg = pickle.loads(self.conn.recv_bytes())
                except (EOFError, OSError):
                    self.parent_alive = False
                    break
                if msg[0] == "close":
                    self.outcome = msg[1]
                    break
                if msg[0] == "stop":  # the parent gave up mid-run (LogProcess.close): no serving after
                    self.outcome = {"status": "INTERRUPTED", "reason": "the log process was stopped mid-run"}
                    self.parent_alive = False
                    break
                self._guarded(self._take, msg)
                _tell_failure(self.conn, self.view)
        finally:
            self._finish()

    def _take(self, msg: tuple) -> None:
        sink, view = self.sink, self.view
        if msg[0] == "ticks":
            if sink is not None:
                for lt in msg[1]:
                    sink.write_tick(lt)  # refines each (its /tf), which the view keeps as it is
            if view is not None:
                view.ticks(msg[1])
        elif msg[0] == "structure":
            if sink is not None:
                sink.write_structure(msg[1], msg[2])
            if view is not None:
                view.structure(msg[1], msg[2])

    def _guarded(self, fn, *args) -> None:
        """``fn(*args)``; a failure (disk full, file too large) stops the log, with why."""
        from ..errors import describe_write_error

        try:
            fn(*args)
        except Exception as exc:  # noqa: BLE001 - said to the parent
            self.error = describe_write_error(exc, self.path or "the live view's feed")
            self.outcome = {"status": "ERROR", "reason": self.error}
            if self.sink is not None:
                self.sink.failed = self.sink.failed or isinstance(exc, OSError)  # a torn file is left unfinalized

    def _finish(self) -> None:
        from ..errors import describe_write_error

        try:
            if self.sink is not None:
                self.sink.finish(self.outcome)
        except Exception as exc:  # noqa: BLE001
            self.error = self.error or describe_write_error(exc, self.path or "the live view's feed")
        if self.view is not None:
            self.view.finish(self.outcome)
        try:
            self.conn.send(("error", self.error) if self.error is not None else ("closed",))
        except OSError:
            self.parent_alive = False
        if self.view is not None:
            if self.parent_alive:
                _serve_after(self.conn, self.view, self.path if self.error is None else None)
            self.view.stop()
        self.conn.close()


def _tell_failure(conn, view) -> None:
    """A viewer failure not yet told goes to the parent (its recorder raises it)."""
    line = view.failure() if view is not None else None
    if line is not None:
        conn.send(("viewer-error", line))


def _serve_after(conn, view, path: str | None) -> None:
    """After the run: the written log served (``path``; None: the live
    view stays) until the parent says stop or is gone; a viewer failure meanwhile is told."""
    view.serve_log(path)
    try:
        conn.send(("switched",))
        while True:
            _tell_failure(conn, view)
            if conn.poll(0.5):
                conn.recv()  # ("stop",)
                break
        view.stop()
        _tell_failure(conn, view)  # one that came while it was told to stop: the parent reads it before it ends
    except (EOFError, OSError):  # the parent is gone
        pass


class LogProcess:
    """A log writer process started before its log is known: it imports
    what it writes with (a fresh interpreter's numpy, protobuf, mcap: a few
    tenths of a second) on the other core while the mission process builds
    its world, then waits for :class:`ProcessRecorder` to name the file.
    :meth:`serve` has it serve the live page too; :meth:`discard` ends one
    that will not be used (no file is made)."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_serve, name="reparto-log-writer", daemon=False, args=(child,))
        self.proc.start()
        child.close()
        self.opened = False
        """Set when a :class:`ProcessRecorder` named its file: the recorder owns it then."""
        self.url: str | None = None
        """Where the live page is served (:meth:`serve`), None when it is not."""
        self.viewer_failure: str | None = None
        """The first viewer failure the process told (one line), None while all is well."""
        self._early: list = []  # answers read while looking for a viewer failure

    @property
    def serving(self) -> bool:
        return self.url is not None

    def serve(self, host: str, port: int, mission: str, cpu_budget: float | None = None) -> str:
        """Have the process serve the live page of the run it will log on
        ``host:port`` (0: any free port); returns the URL once it listens.
        Raises OSError (its errno, why) when the address cannot be bound,
        before the world is built."""
        try:
            self.conn.send(("serve", host, int(port), mission, cpu_budget))
            answer = self.conn.recv() if self.conn.poll(120) else None
        except (EOFError, OSError):
            answer = None
        if isinstance(answer, tuple) and answer[0] == "serving":
            self.url = str(answer[1])
            return self.url
        if isinstance(answer, tuple) and answer[0] == "error":
            raise OSError(answer[1], answer[2])
        raise OSError(None, "the log process did not start serving")

    def answer(self, timeout_s: float):
        """The process's next answer (not a viewer failure: those are kept
        in :attr:`viewer_failure`); None on timeout or when it is gone."""
        if self._early:
            return self._early.pop(0)
        deadline = time.monotonic() + timeout_s
        try:
            while self.conn.poll(max(0.0, deadline - time.monotonic())):
                msg = self.conn.recv()
                if not self._kept_failure(msg):
                    return msg
        except (EOFError, OSError):
            pass
        return None

    def poll_failure(self) -> str | None:
        """A viewer failure told since the last look (no wait: one poll)."""
        try:
            while self.conn.poll(0):
                msg = self.conn.recv()
                if not self._kept_failure(msg):
                    self._early.append(msg)
                    break
        except (EOFError, OSError):
            pass
        return self.viewer_failure

    def _kept_failure(self, msg) -> bool:
        if isinstance(msg, tuple) and msg and msg[0] == "viewer-error":
            self.viewer_failure = self.viewer_failure or str(msg[1])
            return True
        return False

    def wait_for_ctrl_c(self, ready: Callable[[], None] = lambda: None) -> int:
        """After the run: the process serves the written log until SIGINT
        (Ctrl-C) or SIGTERM here, then is told to stop; ``ready`` is called
        once those are caught (it says "Ctrl-C to stop"). Returns 3 when the
        viewer failed (it said why on the terminal), else 0."""
        from ..interrupt import until_interrupted

        with until_interrupted():
            try:
                ready()
                while self.proc.is_alive():
                    msg = self.answer(3600)  # failures are kept as they come
                    if msg is None and not self.proc.is_alive():
                        break
            finally:
                self.close()
        return 3 if self.viewer_failure is not None else 0

    def close(self) -> None:
        """Tell the process to stop serving and wait for it (idempotent)."""
        try:
            self.conn.send(("stop",))
        except OSError:
            pass
        self.proc.join(timeout=30)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(timeout=10)
        self.poll_failure()
        self.conn.close()

    def discard(self) -> None:
        """End the process if no recorder opened a log with it (killed: it
        has written nothing; a run's bad input need not wait for its
        imports); else nothing (the recorder closes it), or, when it serves
        the live page, stop it (:meth:`close`)."""
        if self.serving:
            self.close()
            return
        if self.opened:
            return
        self.conn.close()
        self.proc.kill()
        self.proc.join(timeout=10)


class ProcessRecorder(TickObserver):
    """:class:`McapRecorder`'s interface (a tick observer, or written
    directly); the work happens in a child process (``process``: one
    started ahead, :class:`LogProcess`; by default started here)."""

    def __init__(
        self,
        path: str | os.PathLike | None,
        metadata: Mapping[str, Any],
        site: SiteInfo | None = None,
        *,
        send_every_ticks: int = SEND_EVERY_TICKS,
        process: LogProcess | None = None,
        **options,
    ):
        self.path = os.fspath(path) if path is not None else None
        """The log's path; None: no file (a process that only serves the live page)."""
        options.pop("threaded", None)
        self._batch: list[LoggedTick] = []
        self._batch_ticks = max(1, int(send_every_ticks))
        self._select = TickSelector(
            robot_frames=options.get("robot_frames"), **{k: options.pop(k) for k in _SELECT_OPTIONS if k in options}
        )
        writer = process if process is not None else LogProcess()
        self._process = writer
        self._conn, self._proc = writer.conn, writer.proc
        # the file opened (or why not) before the mission's first tick
        writer.opened = True
        try:
            self._conn.send(("open", self.path, dict(metadata), site, options))
        except OSError:  # the process died starting
            pass
        answer = writer.answer(120)
        if answer != "ready":
            self._conn.close()
            self._proc.join(timeout=10)
            raise LogWriteError(
                answer[1]
                if isinstance(answer, tuple) and answer[0] == "error"
                else f"log: the log writer process did not start writing {self.path}"
            )
        self.warnings_given: set[str] = set()
        self._closed = False

    def write_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        self._flush()
        self._select.structure(nodes)
        self._send(("structure", list(nodes), t_s))

    def write_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        if self._closed:
            raise RuntimeError("log already closed")
        self._batch.append(self._select(record, telemetry, blackboard))
        if len(self._batch) >= self._batch_ticks:
            self._flush()

    def _flush(self) -> None:
        """Send the ticks selected since the last send."""
        if self._batch:
            batch, self._batch = self._batch, []
            self._send(("ticks", batch))

    def close(self, outcome: Mapping[str, Any] | None = None) -> None:
        """Finish the log (idempotent); waits until the child has written it.
        Raises :class:`LogWriteError` when the child could not write it."""
        if self._closed:
            return
        self._flush()  # a child that died raises LogWriteError here, with why
        self._closed = True
        try:
            self._conn.send_bytes(pickle.dumps(("close", dict(outcome or {"status": "SUCCESS"}))))
        except OSError:
            pass
        error = self._child_error(timeout_s=120)
        self._end()
        if error is not None:
            raise LogWriteError(error)

    def _end(self) -> None:
        """The log is closed: the process ends (it has nothing more to do)."""
        self._conn.close()
        self._proc.join(timeout=120)

    # the runner's observer calls
    on_structure = write_structure
    on_tick = write_tick

    def on_close(self, outcome) -> None:
        """The run's :class:`~reparto.framework.runner.Outcome` ends the log."""
        self.close(outcome.as_dict())

    def _child_error(self, timeout_s: float) -> str | None:
        """The child's last word: None when it closed the log, else why not."""
        answer = self._process.answer(timeout_s)
        if isinstance(answer, tuple) and answer[0] == "closed":
            return None
        if isinstance(answer, tuple) and answer[0] == "error":
            return str(answer[1])
        self._proc.join(timeout=5)
        code = self._proc.exitcode
        how = (
            f"was killed by {signal.Signals(-code).name}"
            if code is not None and code < 0
            else f"exited with code {code}"
            if code is not None
            else "stopped answering"
        )
        return f"log: the log writer process {how} writing {self.path}"

    @property
    def closed(self) -> bool:
        return self._closed

    def _send(self, msg: tuple) -> None:
        if self._closed:
            raise RuntimeError("log already closed")
        try:
            data = wire.dumps(msg)
        except Exception:  # noqa: BLE001 - a lock, a custom object: logged as its repr
            data = wire.dumps(self._picklable(msg))
        try:
            self._conn.send_bytes(data)
        except OSError:  # the child died: it said why before it went
            self._closed = True
            error = self._child_error(timeout_s=5)
            self._conn.close()
            self._proc.join(timeout=10)
            raise LogWriteError(error or f"log: the log writer process ended writing {self.path}") from None

    def _picklable(self, msg: tuple) -> tuple:
        """``msg`` with every blackboard value that cannot be pickled
        replaced by its repr (what the recorder writes for any value it
        cannot encode), and a warning in the log the first time for a key."""
        if msg[0] != "ticks":
            return msg
        return ("ticks", [self._picklable_tick(lt) for lt in msg[1]])

    def _picklable_tick(self, lt: LoggedTick) -> LoggedTick:
        notes: list[LogMessage] = []
        writes = _picklable_values(lt.writes, notes, self.warnings_given)
        snapshot = _picklable_values(lt.snapshot, notes, self.warnings_given)
        return dataclasses.replace(lt, writes=writes, snapshot=snapshot, messages=lt.messages + tuple(notes))


FLUSH_AFTER_S = 0.1
"""With a live view, ticks go to the log process also once this much wall
time has passed since the last send (one ``perf_counter`` compare a tick):
at ``--speed 1`` twenty ticks are a second, a step the page would show; at
``--speed max`` they take ~25-40 ms and the batching is as without a view."""


class ViewRecorder(ProcessRecorder):
    """A :class:`ProcessRecorder` whose process also serves the live page
    (:meth:`LogProcess.serve`; ``path`` None: it only serves). Batches are
    also sent after :data:`FLUSH_AFTER_S`, and a viewer failure the process
    told is raised (:class:`~reparto.framework.view.live.ViewerError`, once a
    send: one poll of the pipe, never a tick) so the run ends as ERROR.
    After the run the process goes on serving: :meth:`LogProcess.wait_for_ctrl_c`."""

    name = "live view"

    def __init__(self, path, metadata, site=None, *, process: LogProcess, **options):
        super().__init__(path, metadata, site, process=process, **options)
        self._sent_at = time.perf_counter()

    def write_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        if self._closed:
            raise RuntimeError("log already closed")
        self._batch.append(self._select(record, telemetry, blackboard))
        if len(self._batch) >= self._batch_ticks or time.perf_counter() - self._sent_at >= FLUSH_AFTER_S:
            self._flush()
            self._sent_at = time.perf_counter()
            failure = self._process.poll_failure()
            if failure is not None and not self._raised:
                self._raised = True
                from ..view.live import ViewerError

                raise ViewerError(failure)

    on_tick = write_tick
    _raised = False

    def close(self, outcome: Mapping[str, Any] | None = None) -> None:
        """Finish the log as :meth:`ProcessRecorder.close`; a viewer failure
        told after the last tick (and not raised yet) is raised here."""
        super().close(outcome)
        if self._process.viewer_failure is not None and not self._raised:
            if outcome is None or outcome.get("status") != "ERROR":
                self._raised = True
                from ..view.live import ViewerError

                raise ViewerError(self._process.viewer_failure)

    def _end(self) -> None:
        """The process goes on serving (the written log) until told to stop."""
