"""The recorder in a child process: logging off the tick's critical path.

Encoding a tick into Foxglove messages and MCAP records is pure Python work
(~0.4 ms a tick on this machine) that a thread cannot take off the tick,
because it holds the GIL. :class:`ProcessRecorder` has the interface of
:class:`~reparto.framework.log.recorder.McapRecorder` but only pickles each
tick's records down a pipe; a child process (on the second core) runs an
unthreaded McapRecorder on them. ``bench/mission.py`` measures the
difference (``log.overhead_fraction``).

The child ignores SIGINT/SIGTERM (the parent stops the mission and closes
the log); if the parent dies, even by SIGKILL, the child reads end-of-file
and finalizes the log with outcome INTERRUPTED, so a killed run leaves a
complete, indexed file.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
from typing import Any, Mapping, Sequence

from ..observer import TickObserver
from ..ticks import NodeInfo, Telemetry, TickRecord
from ..world import SiteInfo

# The blackboard keys the recorder's world channels read every tick; the
# whole blackboard only goes over for the periodic snapshot.
_WORLD_KEYS = ("robot_pose_est",)
_CHANGING_KEYS = ("particles", "route")


def _serve(conn, path: str, metadata: dict, site: SiteInfo | None, options: dict) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    os.nice(10)  # the mission first: the log uses what the tick leaves of the cores
    from .recorder import McapRecorder

    rec = McapRecorder(path, metadata, site, threaded=False, **options)
    conn.send("ready")
    outcome: dict = {"status": "INTERRUPTED", "reason": "the process that ran the mission died"}
    mirror: dict = {}  # the parent's blackboard, as far as the recorder reads it
    try:
        while True:
            try:
                msg = pickle.loads(conn.recv_bytes())
            except (EOFError, OSError):
                break
            kind = msg[0]
            if kind == "tick":
                _, record, telemetry, part, full = msg
                mirror = part if full else {**mirror, **part}
                rec.write_tick(record, telemetry, mirror)
            elif kind == "structure":
                rec.write_structure(msg[1], msg[2])
            elif kind == "close":
                outcome = msg[1]
                break
    finally:
        rec.close(outcome)
        conn.close()


class ProcessRecorder(TickObserver):
    """:class:`McapRecorder`'s interface (a tick observer, or written
    directly); the work happens in a child process."""

    def __init__(self, path: str | os.PathLike, metadata: Mapping[str, Any], site: SiteInfo | None = None,
                 *, snapshot_period_s: float = 5.0, **options):
        self.path = os.fspath(path)
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=True)
        self._proc = ctx.Process(target=_serve, name="reparto-log-writer", daemon=False,
                                 args=(child, self.path, dict(metadata), site,
                                       dict(options, snapshot_period_s=snapshot_period_s)))
        self._proc.start()
        child.close()
        # start-up (imports, opening the file) before the mission's first tick
        if not self._conn.poll(120) or self._conn.recv() != "ready":
            raise RuntimeError("the log writer process did not start")
        self._snapshot_period = snapshot_period_s
        self._last_snapshot_t: float | None = None
        self._sent: dict[str, Any] = {}
        self._closed = False

    def write_structure(self, nodes: Sequence[NodeInfo], t_s: float) -> None:
        self._send(("structure", list(nodes), t_s))

    def write_tick(self, record: TickRecord, telemetry: Telemetry | None, blackboard: Mapping[str, Any]) -> None:
        part, full = self._blackboard_part(record.t_s, blackboard)
        self._send(("tick", record, telemetry, part, full))

    def close(self, outcome: Mapping[str, Any] | None = None) -> None:
        """Finish the log (idempotent); waits until the child has written it."""
        if self._closed:
            return
        self._closed = True
        try:
            self._send_close(dict(outcome or {"status": "SUCCESS"}))
        except (BrokenPipeError, OSError):
            pass
        self._conn.close()
        self._proc.join(timeout=120)

    # the runner's observer calls
    on_structure = write_structure
    on_tick = write_tick

    def on_close(self, outcome) -> None:
        """The run's :class:`~reparto.framework.runner.Outcome` ends the log."""
        self.close(outcome.as_dict())

    def _send_close(self, outcome: dict) -> None:
        self._conn.send_bytes(pickle.dumps(("close", outcome)))

    @property
    def closed(self) -> bool:
        return self._closed

    def _send(self, msg: tuple) -> None:
        if self._closed:
            raise RuntimeError("log already closed")
        self._conn.send_bytes(pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL))

    def _blackboard_part(self, t_s: float, bb: Mapping[str, Any]) -> tuple[dict[str, Any], bool]:
        """What the child needs to mirror the blackboard as the recorder
        reads it: everything when a snapshot is due (same rule as the
        recorder's; ``full`` True), else the pose, and the large values only
        when a new object was written (the child keeps the last one)."""
        last = self._last_snapshot_t
        if last is None or t_s - last >= self._snapshot_period - 1e-9:
            self._last_snapshot_t = t_s
            part = dict(bb.items())
            self._sent.update({k: part.get(k) for k in _CHANGING_KEYS})
            return part, True
        part = {k: bb.get(k) for k in _WORLD_KEYS if k in bb}
        for key in _CHANGING_KEYS:
            value = bb.get(key)
            if value is not None and self._sent.get(key) is not value:  # a new object: a write
                self._sent[key] = value
                part[key] = value
        return part, False
