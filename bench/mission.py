"""Whole missions: real-time factor and delivery success rate.

* ``mission.rtf``: simulated seconds per wall second of the tick loop of
  ``missions/deliver_parcel.yaml`` (seed 0) with full MCAP logging, headless,
  on this machine; ``mission.rtf_no_log`` is the same run without the log, so
  ``log.overhead_fraction`` = wall(log) / wall(no log) - 1 comes from the
  same seed side by side (three rounds, medians, spread beside; the log written by
  a ProcessRecorder as ``reparto run`` does; for comparison the
  ProcessRecorder as it was before, each tick pickled by plain ``pickle`` and
  sent alone, ``log.overhead_fraction_process_plain``, and the in-process
  threaded recorder). Start-up (imports, building the world, and the
  one-off compilation of the render pipelines, ``mission.renderer_warm_up_s``)
  is outside the loop and reported apart. CPU time beside wall:
  ``log.overhead_cpu_fraction`` is the mission process's CPU with the log
  over without (medians; ``_spread`` from the rounds' pairs), and
  ``log.tick_cpu_fraction`` the log's direct share: the mission thread's
  CPU inside the calls the log adds to a tick (the runner's tick record,
  the telemetry, the recorder's ``on_tick``; ``log.tick_cpu_s`` by part,
  ``log.tick_cpu_us_per_tick``) over the no-log run's CPU.
* ``delivery.success_rate``: the batch ``bench/batches/delivery.yaml``
  (seeds 1..``SEEDS``, each a random start pose and the default sensor
  noise) through ``reparto batch``'s engine on 2 workers. A run counts only
  if the mission succeeds *and* ground truth (read in the worker, never by
  a skill) has parcel 7 resting on table_C's top and the base never touched
  the scene. ``delivery.success_wilson95`` is its Wilson 95 % interval;
  failures are listed with their failing leaf and reason.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from reparto.framework.batch.grade import parcel_on_table as delivered  # noqa: F401 (tests import it from here)
from reparto.framework.batch.results import wilson_interval

REPO = Path(__file__).resolve().parents[1]
MISSION = REPO / "missions" / "deliver_parcel.yaml"
BATCH = REPO / "bench" / "batches" / "delivery.yaml"
SEEDS = int(os.environ.get("REPARTO_BENCH_SEEDS", "20"))
PAIRS = int(os.environ.get("REPARTO_BENCH_ROUNDS", "3"))
sys.path.insert(0, str(REPO / "bench"))
from _stats import figure, spread  # noqa: E402


class GradingBackend:
    """Passes everything through; on close, keeps the final ground truth."""

    def __init__(self, inner):
        self.inner, self.world, self.truth = inner, inner.world, inner.truth
        self.final_objects: dict = {}

    def step(self, dt_s):
        self.inner.step(dt_s)

    def telemetry(self):
        return self.inner.telemetry()

    def close(self):
        self.final_objects = self.truth.object_poses()
        self.inner.close()


class _TickCpu:
    """The mission thread's CPU seconds (``time.thread_time``) inside the
    calls the log adds to a tick: the runner's tick record, the telemetry
    and the recorder's ``on_tick`` (each wrapped, ~1 us a tick for the two
    clock reads). Read beside the whole run's CPU it is the log's direct
    share of the tick, steadier than the with/without difference of two
    runs on a shared machine (it misses what the log costs the rest of the
    tick: caches, the second core's neighbour)."""

    def __init__(self) -> None:
        self.s = {"record": 0.0, "telemetry": 0.0, "recorder": 0.0}

    def wrap(self, part: str, fn):
        clock, s = time.thread_time, self.s

        def timed(*args):
            t0 = clock()
            try:
                return fn(*args)
            finally:
                s[part] += clock() - t0

        return timed


def run_one(seed: int, log: bool | str) -> dict:
    """One mission; ``log``: False, True / "process" (ProcessRecorder, as
    ``reparto run``), "thread" (the in-process McapRecorder) or
    "process_plain" (the ProcessRecorder as it was before: every tick sent
    alone, pickled by plain ``pickle``; patched here, in this fresh process)."""
    import pickle

    from reparto.framework.launch import log_world, prepare
    from reparto.framework.log import McapRecorder, ProcessRecorder, wire

    options = {}
    if log == "process_plain":
        wire.dumps = lambda msg: pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
        options = {"send_every_ticks": 1}

    tick_cpu = _TickCpu() if log in (True, "process") else None
    if tick_cpu is not None:  # this fresh process runs one mission: the runner's method patched here
        from reparto.framework.runner import Runner

        Runner._record = tick_cpu.wrap("record", Runner._record)
    run = prepare(MISSION, seed=seed)
    mission, scene = run.mission, run.scene
    inner = run.make_backend(warm_renderer=False)
    startup_renderer_s = inner.warm_up_renderer()
    backend = GradingBackend(inner)
    recorder = None
    with tempfile.TemporaryDirectory() as tmp:
        if log:
            cls = McapRecorder if log == "thread" else ProcessRecorder
            recorder = cls(
                str(Path(tmp) / "log.mcap"),
                {"seed": str(seed)},
                site=backend.world.site(),
                **log_world(scene, inner),
                **options,
            )
            if tick_cpu is not None:
                recorder.on_tick = tick_cpu.wrap("recorder", recorder.on_tick)
                backend.telemetry = tick_cpu.wrap("telemetry", backend.telemetry)
        cpu0, child0 = time.process_time(), _children_cpu_s()
        outcome = run.run(backend=backend, observers=[recorder] if recorder else [])
        cpu_s, writer_cpu_s = time.process_time() - cpu0, _children_cpu_s() - child0
    bb = mission.blackboard
    ok = outcome.status == "SUCCESS" and delivered(backend.final_objects, scene, bb["parcel"], bb["dropoff"])
    return {
        "seed": seed,
        "log": log,
        "status": outcome.status,
        "delivered": ok,
        "sim_s": outcome.sim_time_s,
        "ticks": outcome.ticks,
        "wall_s": outcome.wall_time_s,
        "renderer_warm_up_s": startup_renderer_s,
        "cpu_s": cpu_s,
        "writer_cpu_s": writer_cpu_s,
        "tick_cpu_s": tick_cpu.s if tick_cpu is not None else None,
        "failure_chain": [f"{c['name']}: {c['feedback']}" for c in outcome.failure_chain],
    }


def _children_cpu_s() -> float:
    """CPU seconds of this process's finished children (the log writer process)."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def delivery_batch() -> list[dict]:
    """The rows of ``bench/batches/delivery.yaml`` over seeds 1..SEEDS."""
    from reparto.framework.batch.engine import run_batch
    from reparto.framework.batch.spec import load_batch

    spec = load_batch(BATCH)
    spec.seeds = list(range(1, SEEDS + 1))
    with tempfile.TemporaryDirectory() as tmp:
        return run_batch(spec, Path(tmp) / "delivery", workers=2).rows


def _fresh(ctx, fn, *args):
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        return pool.submit(fn, *args).result()


def main(argv: list[str] | None = None) -> None:
    global SEEDS, PAIRS
    import argparse

    ap = argparse.ArgumentParser(description="Whole missions: real-time factor and delivery success rate.")
    ap.add_argument("--seeds", type=int, default=SEEDS, help=f"delivery trials (default {SEEDS})")
    ap.add_argument("--rounds", type=int, default=PAIRS, help=f"speed rounds of each kind (default {PAIRS})")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.rounds < 1:
        ap.error("--seeds and --rounds must be at least 1")
    SEEDS, PAIRS = args.seeds, args.rounds
    t0 = time.perf_counter()
    spawn = multiprocessing.get_context("spawn")
    # The speed runs: the same seed without the log, with the log in a child
    # process (as `reparto run` does) and with the in-process threaded
    # recorder, one after the other, each in a fresh process, nothing else
    # running; PAIRS rounds, the medians of each kind compared (the fastest
    # beside them in the spread).
    kinds = (("none", False), ("process", True), ("process_plain", "process_plain"), ("thread", "thread"))
    runs: dict[str, list] = {kind: [] for kind, _log in kinds}
    for _ in range(PAIRS):
        for kind, log in kinds:
            runs[kind].append(_fresh(spawn, run_one, 0, log))
    seed0 = runs["process"][0]
    mission_out: dict = {}
    rtf = {kind: [r["sim_s"] / r["wall_s"] for r in rs] for kind, rs in runs.items()}
    figure(mission_out, "rtf", rtf["process"], higher_is_better=True)
    figure(mission_out, "rtf_no_log", rtf["none"], higher_is_better=True)
    wall = {kind: [r["wall_s"] for r in rs] for kind, rs in runs.items()}
    log_out: dict = {}
    # overhead: of the median walls; its spread from the rounds' own pairs
    log_out["overhead_fraction"] = round(statistics.median(wall["process"]) / statistics.median(wall["none"]) - 1.0, 3)
    log_out["overhead_fraction_spread"] = spread(
        [w / n - 1.0 for w, n in zip(wall["process"], wall["none"])], higher_is_better=False, digits=3
    )
    log_out["overhead_fraction_in_process_thread"] = round(
        statistics.median(wall["thread"]) / statistics.median(wall["none"]) - 1.0, 3
    )
    log_out["overhead_fraction_process_plain"] = round(
        statistics.median(wall["process_plain"]) / statistics.median(wall["none"]) - 1.0, 3
    )
    log_out["overhead_walls_s"] = {k: [round(w, 3) for w in ws] for k, ws in wall.items()}
    # CPU time is steadier than wall time on a shared machine: the mission
    # process's CPU with the log over without (what the tick pays), and the
    # writer process's CPU (what the other core pays), of the medians
    cpu_none = statistics.median(r["cpu_s"] for r in runs["none"])
    for kind, suffix in (("process", ""), ("process_plain", "_process_plain")):
        cpu = statistics.median(r["cpu_s"] for r in runs[kind])
        log_out["overhead_cpu_fraction" + suffix] = round(cpu / cpu_none - 1.0, 3)
        log_out["overhead_cpu_fraction" + suffix + "_spread"] = spread(
            [r["cpu_s"] / n["cpu_s"] - 1.0 for r, n in zip(runs[kind], runs["none"])], higher_is_better=False, digits=3
        )
        writer = statistics.median(r["writer_cpu_s"] for r in runs[kind])
        log_out["writer_cpu_fraction" + suffix] = round(writer / cpu_none, 3)
    # the log's direct share of the tick: the mission thread's CPU in the
    # calls the log adds, over the no-log run's CPU (medians; parts beside)
    parts = {
        k: statistics.median(r["tick_cpu_s"][k] for r in runs["process"]) for k in runs["process"][0]["tick_cpu_s"]
    }
    log_out["tick_cpu_fraction"] = round(sum(parts.values()) / cpu_none, 3)
    log_out["tick_cpu_s"] = {k: round(v, 4) for k, v in parts.items()}
    log_out["tick_cpu_us_per_tick"] = round(sum(parts.values()) / seed0["ticks"] * 1e6, 1)
    trials = delivery_batch()
    ok = [t for t in trials if t["success"]]
    failures = [
        {
            "seed": t["seed"],
            "status": t["status"],
            "leaf": t["leaf"],
            "reason": t["reason"][:120],
            "failed": t["failed"],
        }
        for t in trials
        if not t["success"]
    ]
    print(
        json.dumps(
            {
                "mission": {
                    **mission_out,
                    "rounds": PAIRS,
                    "sim_s_seed0": round(seed0["sim_s"], 2),
                    "seed0_status": seed0["status"],
                    "renderer_warm_up_s": round(statistics.median(r["renderer_warm_up_s"] for r in runs["process"]), 2),
                },
                "log": log_out,
                "delivery": {
                    "success_rate": round(len(ok) / len(trials), 3),
                    "trials": len(trials),
                    "success_wilson95": [round(v, 3) for v in wilson_interval(len(ok), len(trials))],
                    "median_mission_s": round(statistics.median(t["sim_time_s"] for t in ok), 1) if ok else None,
                    "failures": failures,
                },
                "mission_bench": {"wall_s": round(time.perf_counter() - t0, 1)},
            }
        )
    )


if __name__ == "__main__":
    sys.exit(main())
