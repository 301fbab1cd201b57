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
from collections.abc import Mapping, Sequence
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
    meanwhile); a parent that gives up before (end-of-file) leaves no file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    os.nice(10)  # the mission first: the log uses what the tick leaves of the cores
    from ..errors import describe_write_error
    from .recorder import LogWriter

    try:
        _open, path, metadata, site, options = conn.recv()
    except (EOFError, OSError):
        conn.close()
        return
    try:
        sink = LogWriter(path, metadata, site, defer_world=True, **options)
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        conn.send(("error", describe_write_error(exc, path)))
        conn.close()
        return
    conn.send("ready")
    outcome: dict = {"status": "INTERRUPTED", "reason": "the process that ran the mission died"}
    error: str | None = None
    try:
        try:
            sink.write_world()
        except Exception as exc:  # noqa: BLE001 - a bad URDF, a full disk: the run is an error
            error = describe_write_error(exc, path)
            outcome = {"status": "ERROR", "reason": error}
            sink.failed = sink.failed or isinstance(exc, OSError)  # a torn file is left unfinalized
            raise _Stop from None
        while True:
            try:
                msg = pickle.loads(conn.recv_bytes())
            except (EOFError, OSError):
                break
            kind = msg[0]
            try:
                if kind == "ticks":
                    for lt in msg[1]:
                        sink.write_tick(lt)
                elif kind == "structure":
                    sink.write_structure(msg[1], msg[2])
                elif kind == "close":
                    outcome = msg[1]
                    break
            except Exception as exc:  # noqa: BLE001 - disk full, file too large: stop, say why
                error = describe_write_error(exc, path)
                outcome = {"status": "ERROR", "reason": error}
                sink.failed = sink.failed or isinstance(exc, OSError)  # a torn file is left unfinalized
                break
    except _Stop:
        pass
    finally:
        try:
            sink.finish(outcome)
        except Exception as exc:  # noqa: BLE001
            error = error or describe_write_error(exc, path)
        try:
            conn.send(("error", error) if error is not None else ("closed",))
        except OSError:
            pass
        conn.close()


class LogProcess:
    """A log writer process started before its log is known: it imports
    what it writes with (a fresh interpreter's numpy, protobuf, mcap: a few
    tenths of a second) on the other core while the mission process builds
    its world, then waits for :class:`ProcessRecorder` to name the file.
    :meth:`discard` ends one that will not be used (no file is made)."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_serve, name="reparto-log-writer", daemon=False, args=(child,))
        self.proc.start()
        child.close()
        self.opened = False
        """Set when a :class:`ProcessRecorder` named its file: the recorder owns it then."""

    def discard(self) -> None:
        """End the process if no recorder opened a log with it (killed: it
        has written nothing; a run's bad input need not wait for its
        imports); else nothing (the recorder closes it)."""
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
        path: str | os.PathLike,
        metadata: Mapping[str, Any],
        site: SiteInfo | None = None,
        *,
        send_every_ticks: int = SEND_EVERY_TICKS,
        process: LogProcess | None = None,
        **options,
    ):
        self.path = os.fspath(path)
        options.pop("threaded", None)
        self._batch: list[LoggedTick] = []
        self._batch_ticks = max(1, int(send_every_ticks))
        self._select = TickSelector(
            robot_frames=options.get("robot_frames"), **{k: options.pop(k) for k in _SELECT_OPTIONS if k in options}
        )
        writer = process if process is not None else LogProcess()
        self._conn, self._proc = writer.conn, writer.proc
        # the file opened (or why not) before the mission's first tick
        writer.opened = True
        try:
            self._conn.send(("open", self.path, dict(metadata), site, options))
            answer = self._conn.recv() if self._conn.poll(120) else None
        except (EOFError, OSError):  # the process died starting
            answer = None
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
        self._conn.close()
        self._proc.join(timeout=120)
        if error is not None:
            raise LogWriteError(error)

    # the runner's observer calls
    on_structure = write_structure
    on_tick = write_tick

    def on_close(self, outcome) -> None:
        """The run's :class:`~reparto.framework.runner.Outcome` ends the log."""
        self.close(outcome.as_dict())

    def _child_error(self, timeout_s: float) -> str | None:
        """The child's last word: None when it closed the log, else why not."""
        try:
            if self._conn.poll(timeout_s):
                answer = self._conn.recv()
                if answer[0] == "closed":
                    return None
                return str(answer[1])
        except (EOFError, OSError):
            pass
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
