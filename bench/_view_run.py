"""``reparto run ARGS`` as bench/view.py times it: the renderer warmed before
the mission, and the run's own CPU told in parts at its start and end.

The real command (``framework.cli.program``, the real observers, server and
log process) with two additions for the benchmark, neither of which changes
what the run does:

* the renderer's first frame is taken before the mission's wall clock starts
  (``make_backend(warm_renderer=True)``, as bench/mission.py does): lavapipe
  compiling its pipelines costs 4-10 s of CPU that varies by seconds from run
  to run, the same work with or without a view, and would drown the view's
  cost in noise;
* at the mission's first tick and after its end (``Runner.run``) a line
  ``bench-cpu {...}`` on stdout gives this process's CPU seconds (ns
  resolution, ``/proc/self/task/*/schedstat``) in parts: the main thread
  (the tick), the view server's threads (``reparto-view*``), other Python
  threads, the native threads (SAPIEN's, lavapipe's), the process in all, and
  its children (the log process: waited for after the end, or, with
  ``--view``, where it serves on after the run, still running); the main
  thread's context switches (``/proc/self/task/TID/status``: voluntary ones
  are mostly waits for the GIL or a pipe, involuntary ones preemptions) and
  the garbage collector's runs and CPU; the main thread's run-queue wait
  (``main_wait``: the second field of its schedstat, ns: time it was
  runnable but another task had its core, what preemption cost it) and the
  mark's wall clock (``wall``, ``time.perf_counter`` s), so that the main
  thread's wall between the marks splits into work, waiting to run, and
  blocked (the rest: the GIL, a pipe, a sleep). The benchmark reads the
  browser's CPU when it sees each line.
"""

from __future__ import annotations

import gc
import json
import os
import resource
import sys
import threading
import time


def cpu_parts() -> dict[str, float]:
    """CPU seconds of this process by part (see the module's docstring)."""
    names = {t.native_id: t.name for t in threading.enumerate()}
    main = threading.main_thread().native_id
    parts = {"main": 0.0, "server": 0.0, "python_other": 0.0}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/schedstat") as f:
                ns = int(f.read().split()[0])
        except (OSError, ValueError, IndexError):
            continue  # the thread ended meanwhile
        name = names.get(int(tid))
        part = (
            "main"
            if int(tid) == main
            else "server"
            if name and name.startswith("reparto-view")
            else "python_other"
            if name is not None
            else None
        )
        if part is not None:
            parts[part] += ns / 1e9
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    parts["process"] = me.ru_utime + me.ru_stime
    parts["native"] = max(0.0, parts["process"] - parts["main"] - parts["server"] - parts["python_other"])
    parts["children"] = kids.ru_utime + kids.ru_stime + _live_children_cpu_s()
    return parts


def _live_children_cpu_s() -> float:
    """CPU seconds so far of this process's children still running (with
    ``--view`` the log process serves on after the run, so it is not yet
    in ``RUSAGE_CHILDREN`` at the run's end), from ``/proc``."""
    import multiprocessing

    total = 0
    for child in multiprocessing.active_children():
        try:
            with open(f"/proc/{child.pid}/stat") as f:
                rest = f.read().rpartition(")")[2].split()
            total += int(rest[11]) + int(rest[12])
        except (OSError, ValueError, IndexError):
            continue  # it ended meanwhile (then it is in RUSAGE_CHILDREN)
    return total / os.sysconf("SC_CLK_TCK")


def main_wait_s() -> float:
    """Seconds the main thread has spent runnable but not running (its
    schedstat's second field, ns): the time preemption took from it."""
    with open(f"/proc/self/task/{threading.main_thread().native_id}/schedstat") as f:
        return int(f.read().split()[1]) / 1e9


def main_switches() -> dict[str, int]:
    """The main thread's context switches so far: ``voluntary`` (it blocked:
    a wait for the GIL, a pipe, a sleep) and ``involuntary`` (preempted)."""
    out = {"voluntary": 0, "involuntary": 0}
    with open(f"/proc/self/task/{threading.main_thread().native_id}/status") as f:
        for line in f:
            if line.startswith("voluntary_ctxt_switches:"):
                out["voluntary"] = int(line.split()[1])
            elif line.startswith("nonvoluntary_ctxt_switches:"):
                out["involuntary"] = int(line.split()[1])
    return out


_GC = {"s": 0.0, "runs": 0, "full": 0}
_gc_started: list[float] = []


def _gc_timer(phase: str, info: dict) -> None:
    """Times the garbage collector (a ``gc.callbacks`` entry): it runs on
    the thread whose allocation triggered it, mostly the tick's."""
    if phase == "start":
        _gc_started.append(time.thread_time())
    elif _gc_started:
        _GC["s"] += time.thread_time() - _gc_started.pop()
        _GC["runs"] += 1
        _GC["full"] += info.get("generation") == 2


def _say(mark: str) -> None:
    print(
        "bench-cpu "
        + json.dumps(
            {
                "mark": mark,
                "wall": time.perf_counter(),
                **cpu_parts(),
                "main_wait": main_wait_s(),
                "switches": main_switches(),
                "gc": _GC["s"],
                "gc_runs": _GC["runs"],
                "gc_full": _GC["full"],
            }
        ),
        flush=True,
    )


def main() -> int:
    from reparto.framework import cli, launch, runner

    make_backend = launch.MissionRun.make_backend
    launch.MissionRun.make_backend = lambda self, warm_renderer=True: make_backend(self, True)
    run = runner.Runner.run

    def timed_run(self, *args, **kwargs):
        _say("start")
        try:
            return run(self, *args, **kwargs)
        finally:
            _say("end")

    runner.Runner.run = timed_run
    gc.callbacks.append(_gc_timer)
    sys.argv = ["reparto", "run", *sys.argv[1:]]
    return cli.program()


if __name__ == "__main__":
    sys.exit(main())
