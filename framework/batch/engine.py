"""Running a batch on Ray: :func:`run_batch`.

The driver keeps N :class:`~.worker.RunWorker` actors busy (one run each at
a time) and writes each finished run's row to ``DIR/runs.jsonl`` at once, so
nothing finished is lost to a crash, a hang or Ctrl-C. Faults:

* a run that kills its worker (segfault, out of memory) is a ``CRASHED`` row
  with the tail of its stderr; the actor is replaced and the batch goes on;
* a run still going at its hang timeout (wall time) is killed with its actor:
  a ``HUNG`` row;
* Ctrl-C (KeyboardInterrupt) stops the actors and the partial results and
  summary are written (the CLI then exits 130);
* ``resume`` skips the runs whose key is already in ``runs.jsonl``.

Ray: a local instance by default (dashboard off, a small object store, no
log streaming to the terminal), or ``address`` (``auto`` or ``HOST:PORT``)
to join a running cluster; each actor takes one CPU.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import Diagnostic, InputError
from .spec import BatchSpec, RunSpec, load_batch
from .worker import RunWorker, no_outcome, stderr_path

OBJECT_STORE_BYTES = 100 * 1024 * 1024
"""Ray's object store on a local instance: rows are small, nothing big travels."""

RESULT_FILE = "runs.jsonl"


@dataclass
class BatchResult:
    """What a batch did: every row (earlier ones too with ``resume``), and
    whether it was interrupted."""

    spec: BatchSpec
    out_dir: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    interrupted: bool = False
    skipped: int = 0
    warm_up_s: list[float] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def exit_code(self) -> int:
        """0 every run succeeded, 1 some failed, 130 interrupted."""
        if self.interrupted:
            return 130
        return 0 if self.rows and all(r.get("success") for r in self.rows) else 1


def project_version() -> str:
    try:
        from importlib.metadata import version

        return version("reparto")
    except Exception:  # noqa: BLE001
        return "unknown"


def read_rows(out_dir: Path) -> list[dict[str, Any]]:
    """The rows already in ``out_dir`` (a torn last line, from a killed driver, is dropped)."""
    path = out_dir / RESULT_FILE
    rows = []
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return rows


LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""Ray's switch for single-machine instances (off by default on Windows and
macOS): set to 0, a node's address is the loopback address and every Ray
server binds to it. Without it, Ray 2.x resolves even ``127.0.0.1`` to the
machine's address and its servers listen on all interfaces."""


@contextlib.contextmanager
def loopback_only():
    """While inside: a Ray instance started here listens on loopback only
    (see :data:`LOOPBACK_ENV`; the servers are child processes, they read
    the environment; the driver reads Ray's constant, set here too). Both
    are restored on exit, so a later ``address=`` joins a real cluster."""
    from ray._private import ray_constants

    saved_env, saved_const = os.environ.get(LOOPBACK_ENV), ray_constants.ENABLE_RAY_CLUSTER
    os.environ[LOOPBACK_ENV] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = saved_const
        if saved_env is None:
            os.environ.pop(LOOPBACK_ENV, None)
        else:
            os.environ[LOOPBACK_ENV] = saved_env


def _is_loopback(address: str) -> bool:
    """``HOST:PORT`` with a loopback HOST (127.x, ::1, localhost)."""
    import ipaddress

    host = address.rsplit(":", 1)[0].strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def connect(address: str | None, workers: int) -> None:
    """Start a local Ray instance (its own, on loopback only: never one that
    another program started on this machine), or join ``address``; an
    unreachable address is an :class:`InputError` (nothing has run)."""
    import ray

    if ray.is_initialized():
        return
    quiet: dict[str, Any] = {
        "include_dashboard": False,
        "logging_level": logging.WARNING,
        "log_to_driver": False,
        "configure_logging": True,
    }
    try:
        if address and _is_loopback(address):  # a cluster on loopback: this driver's address is loopback too
            with loopback_only():
                ray.init(address=address, **quiet)
        elif address:
            ray.init(address=address, **quiet)
        else:
            with loopback_only():
                ray.init(address="local", num_cpus=workers, object_store_memory=OBJECT_STORE_BYTES, **quiet)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise InputError(
            Diagnostic(
                "--address",
                1,
                1,
                f"cannot join Ray cluster {address!r}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
            )
        ) from None


def run_batch(
    batch: str | Path | BatchSpec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    on_row: Callable[[dict[str, Any], int, int, int], None] | None = None,
    shutdown: bool = True,
    worker_class: type = RunWorker,
) -> BatchResult:
    """Run every run of ``batch`` (a batch file or a loaded spec) on Ray,
    writing rows, tables, summary and report into ``out_dir``.

    ``workers``: actors (default: the CPUs Ray has, at most the number of
    runs); ``on_row(row, done, total, successes)`` after each run (progress display);
    ``worker_class``: a :class:`RunWorker` subclass (tests inject faults with one).
    Bad input raises :class:`InputError` before any run starts."""
    import ray

    from .results import write_outputs

    spec = batch if isinstance(batch, BatchSpec) else load_batch(batch)
    out = Path(out_dir)
    version = project_version()
    existing = read_rows(out) if resume else []
    if not resume and (out / RESULT_FILE).exists():
        raise InputError(
            Diagnostic(
                str(out),
                1,
                1,
                f"already holds a batch ({RESULT_FILE})",
                "use --resume to continue it, or another -o DIR",
            )
        )
    done_keys = {r["key"] for r in existing}
    todo = [s for s in spec.runs() if s.key(version) not in done_keys]
    result = BatchResult(spec, out, list(existing), skipped=len(spec.runs()) - len(todo))
    out.mkdir(parents=True, exist_ok=True)
    connect(address, workers or os.cpu_count() or 1)
    t0 = time.perf_counter()
    try:
        if todo:
            n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
            _drive(spec, todo, out, version, min(n, len(todo)), result, on_row, worker_class)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        result.wall_s = time.perf_counter() - t0
        if shutdown and not address:
            ray.shutdown()
        write_outputs(result)
    return result


class _Pool:
    """The actors, replaced when one dies or is killed. A new actor warms
    up (imports, renderer, first world) before it gets a run, so a run's
    hang timer never counts a warm-up."""

    def __init__(self, n: int, out: Path, version: str, warm_spec: dict[str, Any], worker_class: type):
        import ray

        self._cls: Any = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(worker_class)
        self.out, self.version, self.warm_spec = out, version, warm_spec
        self.actors: list[Any] = [self._cls.remote(str(out), version) for _ in range(n)]
        # warm-up errors (a scene that does not build) surface here, before any run
        self.warm_up_s = ray.get([a.warm_up.remote(warm_spec) for a in self.actors])
        self.warming: dict[Any, int] = {}

    def replace(self, i: int) -> None:
        import ray

        ray.kill(self.actors[i], no_restart=True)
        self.actors[i] = self._cls.remote(str(self.out), self.version)
        self.warming[self.actors[i].warm_up.remote(self.warm_spec)] = i


def _drive(
    spec: BatchSpec,
    todo: list[RunSpec],
    out: Path,
    version: str,
    n: int,
    result: BatchResult,
    on_row,
    worker_class: type,
) -> None:
    import ray

    pool = _Pool(n, out, version, todo[0].as_dict(), worker_class)
    result.warm_up_s = list(pool.warm_up_s)
    queue = deque(todo)
    inflight: dict[Any, tuple[int, RunSpec, float]] = {}
    idle = list(range(n))
    limits: dict[str, float] = {}
    total = len(result.rows) + len(todo)
    rows_file = open(out / RESULT_FILE, "a", encoding="utf-8")
    try:
        while queue or inflight:
            while idle and queue:
                i, s = idle.pop(), queue.popleft()
                ref = pool.actors[i].run.remote(s.as_dict(), spec.keep_logs, spec.expect)
                inflight[ref] = (i, s, time.monotonic())
            ready, _ = ray.wait(list(inflight) + list(pool.warming), num_returns=1, timeout=0.5)
            finished: list[tuple[int | None, RunSpec, dict[str, Any]]] = []
            for ref in ready:
                if ref in pool.warming:  # a replacement actor is ready (or broken: its first run tells)
                    idle.append(pool.warming.pop(ref))
                    continue
                i, s, _t = inflight.pop(ref)
                slot: int | None = i  # None: its worker is replaced, the new one joins when warm
                try:
                    row = ray.get(ref)
                except ray.exceptions.RayActorError as exc:
                    row = _broken(s, version, out, "CRASHED", f"the worker died: {_first_line(exc)}")
                    pool.replace(i)
                    slot = None
                except ray.exceptions.RayTaskError as exc:
                    row = _broken(s, version, out, "ERROR", _first_line(exc))
                finished.append((slot, s, row))
            now = time.monotonic()
            for ref, (i, s, t_start) in list(inflight.items()):
                if s.mission not in limits:
                    limits[s.mission] = _mission_limit(s)
                limit = spec.hang_timeout_for(s.time_limit_s or limits[s.mission])
                if now - t_start > limit:
                    inflight.pop(ref)
                    pool.replace(i)
                    finished.append(
                        (None, s, _broken(s, version, out, "HUNG", f"still running after {limit:g} s of wall time"))
                    )
            for slot, s, row in finished:
                row = _with_spec(row, s)
                rows_file.write(json.dumps(row, default=str) + "\n")
                rows_file.flush()
                result.rows.append(row)
                if slot is not None:  # else its replacement joins when warm
                    idle.append(slot)
                if on_row is not None:
                    on_row(row, len(result.rows), total, sum(1 for r in result.rows if r.get("success")))
    finally:
        rows_file.close()
        for a in pool.actors:
            ray.kill(a, no_restart=True)


def _with_spec(row: dict[str, Any], s: RunSpec) -> dict[str, Any]:
    """The spec columns first, then the outcome, grades and timings."""
    spec_cols = {
        "mission": Path(s.mission).name,
        "mission_path": s.mission,
        "scene": s.scene or "",
        "seed": s.seed,
        "overrides": json.dumps(dict(s.overrides), sort_keys=True),
        "world": json.dumps(dict(s.world), sort_keys=True),
        "variant": s.variant(),
        "command": "reparto run " + " ".join(s.cli_args()),
    }
    return spec_cols | row


def _broken(s: RunSpec, version: str, out: Path, status: str, reason: str) -> dict[str, Any]:
    run_id = s.run_id(version)
    err = stderr_path(str(out), run_id)
    tail = ""
    if err.is_file():
        tail = err.read_bytes()[-4000:].decode("utf-8", "replace")
    return {
        "run_id": run_id,
        "key": s.key(version),
        "node": "",
        "node_id": "",
        "pid": 0,
        "log": "",
        **no_outcome(status, reason, status.lower(), tail),
        "wall_s": 0.0,
    }


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[-1][:300] if text else type(exc).__name__


def _mission_limit(s: RunSpec) -> float:
    from ..mission import load_mission
    from ..runner import DEFAULT_TIME_LIMIT_S

    return float(load_mission(s.mission).run.get("time_limit_s", DEFAULT_TIME_LIMIT_S))
