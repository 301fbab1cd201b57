"""A batch worker: one long-lived process that runs missions one at a time.

It keeps what a process pays for once warm across its runs: the Python
imports, the renderer's compiled pipelines (lavapipe JIT-compiles them on a
process's first frame), numba's compiled filters and planners, and each
variant's mission as :func:`~reparto.framework.launch.prepare` loaded it
(like ``reparto run``; once per variant, :meth:`RunWorker.prepare`). The
world is built afresh for every run, so a run has the tick stream of
``reparto run`` whatever ran before it in the worker. Each run is graded by
ground truth here (:mod:`.grade`). :class:`RunWorker` is plain Python; the engine wraps it as
a Ray actor.

While a run goes, the process's stderr (fd 2) goes to a file per run, so
that when a run kills the process the engine can record the tail of what it
printed. A kept log is written in this process (:class:`McapRecorder`, its
writer thread), not by a log-writer child as ``reparto run`` does: starting
and joining that child cost ~2-4 s a run here, more than many runs' tick
loops; the price is that a run which kills its worker loses its log (its
row keeps the stderr tail). The log's content is the same either way.
"""

from __future__ import annotations

import dataclasses
import os
import resource
import socket
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from .spec import RunSpec, resolve_refs


def stderr_path(out_dir: str, run_id: str) -> Path:
    return Path(out_dir) / ".stderr" / f"{run_id}.txt"


def log_path(out_dir: str, run_id: str) -> Path:
    return Path(out_dir) / "logs" / f"{run_id}.mcap"


def no_outcome(status: str, reason: str, failed: str, stderr_tail: str) -> dict[str, Any]:
    """The outcome fields of a row for a run that gave no outcome (it
    raised, its worker died or it hung): ``failed`` names why it counts as failed."""
    return {
        "status": status,
        "reason": reason,
        "leaf": "",
        "leaf_kind": "",
        "leaf_reason": "",
        "sim_time_s": 0.0,
        "tick_wall_s": 0.0,
        "ticks": 0,
        "success": False,
        "failed": failed,
        "stderr_tail": stderr_tail,
    }


class RunWorker:
    """Runs :class:`RunSpec` s; see the module docstring."""

    def __init__(self, out_dir: str, version: str):
        self.out_dir, self.version = out_dir, version
        self.node = socket.gethostname()
        self.warm_s = 0.0
        self._prepared: dict[tuple, Any] = {}

    def prepare(self, s: RunSpec):
        """The run's :class:`~reparto.framework.launch.MissionRun`: the
        mission loaded, overridden and validated in its scene once per
        variant (everything but the seed) for the worker's life, then given
        each run's seed. What it holds is read-only to a run (the mission,
        the scene model, the start); the world is built fresh for every run,
        so a run's tick stream does not depend on the runs before it."""
        from ..launch import prepare

        key = (s.mission, s.scene, s.overrides, s.world)
        template = self._prepared.get(key)
        if template is None:
            template = self._prepared[key] = prepare(
                s.mission,
                seed=s.seed,
                overrides=dict(s.overrides) or None,
                scene=s.scene,
                start=dict(s.world).get("start"),
                world=_world_options(s),
            )
        return dataclasses.replace(template, seed=s.seed, runner=None)

    def ping(self) -> dict[str, Any]:
        import ray

        return {"pid": os.getpid(), "node_id": ray.get_runtime_context().get_node_id()}

    def warm_up(self, spec: dict[str, Any]) -> float:
        """Pay the once-per-process costs now (imports, render pipelines,
        the first world build), outside every run's time; returns seconds."""
        t0 = time.perf_counter()
        from ..log import McapRecorder  # noqa: F401 - imported now, not in the first run that keeps a log
        from ..registry import installed
        from . import grade  # noqa: F401

        installed().names()
        self.prepare(RunSpec(**_spec_args(spec))).make_backend(warm_renderer=True).close()
        self.warm_s = time.perf_counter() - t0
        return self.warm_s

    def run(self, spec: dict[str, Any], keep_logs: str, expect: dict[str, Any]) -> dict[str, Any]:
        """One run, graded; returns its result row (never raises for a
        failed or broken run: that is a row too)."""
        s = RunSpec(**_spec_args(spec))
        run_id = s.run_id(self.version)
        err_file = stderr_path(self.out_dir, run_id)
        err_file.parent.mkdir(parents=True, exist_ok=True)
        saved = os.dup(2)
        with open(err_file, "wb", buffering=0) as f:
            os.dup2(f.fileno(), 2)
            try:
                row = self._run(s, run_id, keep_logs, expect)
            finally:
                sys.stderr.flush()
                os.dup2(saved, 2)
                os.close(saved)
        if row["status"] != "ERROR":
            err_file.unlink(missing_ok=True)
        return row

    def _run(self, s: RunSpec, run_id: str, keep_logs: str, expect: dict[str, Any]) -> dict[str, Any]:
        import ray

        from ..launch import log_world
        from .grade import GradedBackend, grade

        t0 = time.perf_counter()
        row: dict[str, Any] = {
            "run_id": run_id,
            "key": s.key(self.version),
            "node": self.node,
            "node_id": ray.get_runtime_context().get_node_id() if ray.is_initialized() else "",
            "pid": os.getpid(),
            "log": "",
        }
        log = log_path(self.out_dir, run_id) if keep_logs != "none" else None
        try:
            run = self.prepare(s)
            backend = GradedBackend(run.make_backend(warm_renderer=False), run.scene)
            observers = []
            if log is not None:  # in this process: no log-writer process to start per run (seconds here)
                from ..log import McapRecorder

                log.parent.mkdir(parents=True, exist_ok=True)
                meta = run.metadata("reparto run " + " ".join(s.cli_args()))
                observers.append(
                    McapRecorder(str(log), meta, site=backend.world.site(), **log_world(run.scene, backend.inner))
                )
            outcome = run.run(backend=backend, observers=observers, time_limit_s=s.time_limit_s)
            grades = grade(outcome.status, backend, resolve_refs(expect, run.mission.blackboard))
            chain = outcome.failure_chain
            leaf = chain[-1] if chain else {}
            row |= {
                "status": outcome.status,
                "reason": outcome.reason,
                "leaf": leaf.get("name", ""),
                "leaf_kind": leaf.get("kind", ""),
                "leaf_reason": leaf.get("reason", ""),
                "sim_time_s": outcome.sim_time_s,
                "tick_wall_s": outcome.wall_time_s,
                "ticks": outcome.ticks,
            } | grades.as_dict()
        except Exception as exc:  # noqa: BLE001 - a broken run is a row, the batch goes on
            row |= no_outcome("ERROR", f"{type(exc).__name__}: {exc}", "outcome", traceback.format_exc()[-2000:])
        if log is not None and log.exists():
            if keep_logs == "failures" and row.get("success"):
                log.unlink()
            else:
                row["log"] = str(log)
        row["wall_s"] = time.perf_counter() - t0
        row["worker_max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB
        return row


def _spec_args(spec: dict[str, Any]) -> dict[str, Any]:
    return {
        "mission": spec["mission"],
        "scene": spec["scene"],
        "seed": int(spec["seed"]),
        "overrides": tuple(spec["overrides"].items()),
        "world": tuple(spec["world"].items()),
        "time_limit_s": spec["time_limit_s"],
    }


def _world_options(s: RunSpec) -> dict[str, Any] | None:
    return {k: v for k, v in s.world if k != "start"} or None
