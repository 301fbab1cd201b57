"""Start-up of a run: from process start to the mission's first tick.

What ``reparto run missions/deliver_parcel.yaml`` does before its first
tick, in a fresh process, split into phases measured on the system-wide
monotonic clock (so the interpreter's own start counts):

- ``imports_s``: interpreter start and the CLI's imports;
- ``validation_s``: loading the skills, the mission and its scene, checks,
  and the skills' preload (the compiled kernels their ticks need, loaded
  from numba's cache), while the log writer's process, started first as
  ``reparto run`` starts it, imports on the other core;
- ``world_s``: the simulated world (SAPIEN's import, the scene, the robot),
  the log opened and the tree's build;
- ``tick_s``: the first tick itself.

``first_tick_s`` is their sum (the goal's figure): after one untimed cold
start (it fills the OS file cache and numba's cache; ``cold_first_tick_s``),
the median of ``ROUNDS`` warm starts, the spread beside it, as every phase.
``cpu_s`` is the mission process's CPU time to its first tick (its
interpreter start included; the log process's own CPU apart), which a
neighbour on a shared machine adds little to: on a loaded machine compare
that. ``renderer_s`` is what the renderer's first frame costs (lavapipe
compiles its pipelines; measured once, after a start's first tick):
``reparto run`` pays it at the mission's first camera frame, not before
the first tick. ``first_tick_warmed_renderer_s`` is one more start the way
it was before (the renderer warmed while the world is built), for the ratio.
``cli_first_tick_s``: ``reparto run`` itself, interleaved with the phased
starts, the start-up it reports (``--json``), to check that the phased
child starts as the command does.

``python bench/startup.py`` (about 30 s on a quiet machine).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MISSION = REPO / "missions" / "deliver_parcel.yaml"
sys.path.insert(0, str(REPO / "bench"))
from _stats import figure  # noqa: E402

ROUNDS = 5
"""Warm starts whose median is the figure."""

CHILD = r"""
import json, sys, time
t = {"imports": time.monotonic()}
import reparto.framework.cli
from reparto.framework.commands import run as run_command
from reparto.framework.launch import prepare, start_log_process
from reparto.framework.observer import TickObserver
t["imports"] = time.monotonic()
writer = start_log_process()  # as reparto run does: it imports while the mission is validated, the world built
mission_run = prepare(sys.argv[1], seed=0)
t["validation"] = time.monotonic()
cpu = {}

class Phases(TickObserver):
    needs_telemetry = False
    def on_structure(self, nodes, t_s):
        t.setdefault("world", time.monotonic())
    def on_tick(self, record, telemetry, blackboard):
        t.setdefault("tick", time.monotonic())
        cpu.setdefault("s", time.process_time())

outcome = mission_run.run(log=sys.argv[2], observers=[Phases()], time_limit_s=0.05,
                          warm_renderer=sys.argv[3] == "warm", log_process=writer)
renderer_s = None
if sys.argv[4] == "renderer":  # the run closed its world: a new one's first frame
    renderer_s = mission_run.make_backend(warm_renderer=False).warm_up_renderer()
print(json.dumps({"t": t, "cpu_s": cpu["s"], "renderer_s": renderer_s, "status": outcome.status}))
"""

PHASES = ("imports", "validation", "world", "tick")


def one_start(tmp: str, renderer: str = "lazy", measure_renderer: bool = False) -> dict:
    """One fresh process; its phases in seconds."""
    import subprocess

    t0 = time.monotonic()
    res = subprocess.run(
        [
            sys.executable,
            "-c",
            CHILD,
            str(MISSION),
            str(Path(tmp) / f"log{t0}.mcap"),
            renderer,
            "renderer" if measure_renderer else "-",
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=900,
    )
    if res.returncode != 0:
        raise RuntimeError(res.stderr[-2000:])
    out = json.loads(res.stdout.strip().splitlines()[-1])
    marks, phases, prev = out["t"], {}, t0
    for name in PHASES:
        phases[f"{name}_s"] = marks[name] - prev
        prev = marks[name]
    phases["first_tick_s"] = marks["tick"] - t0
    phases["cpu_s"] = out["cpu_s"]
    if out["renderer_s"] is not None:
        phases["renderer_s"] = out["renderer_s"]
    return phases


def cli_start(tmp: str) -> float:
    """``reparto run`` itself, as a user types it: the start-up it reports
    (``--json``'s ``startup_s``: process start to the first tick, from /proc)."""
    import subprocess

    exe = Path(sys.executable).with_name("reparto")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-c", "from reparto.framework.cli import program; program()"]
    log = Path(tmp) / f"cli{time.monotonic()}.mcap"
    args = ["run", str(MISSION), "--json", "--no-report", "--time-limit", "0.1", "--log", str(log)]
    res = subprocess.run(cmd + args, capture_output=True, text=True, cwd=REPO, timeout=900)
    if res.returncode not in (0, 1):  # TIMEOUT (the time limit) is exit 1
        raise RuntimeError(res.stderr[-2000:])
    return float(json.loads(res.stdout)["startup_s"])


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cold = one_start(tmp)
        warm, cli = [], []
        for i in range(ROUNDS):  # the phased start and the CLI's own, interleaved
            warm.append(one_start(tmp, measure_renderer=i == ROUNDS - 1))
            cli.append(cli_start(tmp))
        before = one_start(tmp, "warm")
    result: dict = {}
    for key in ("first_tick_s", "cpu_s", *(f"{name}_s" for name in PHASES)):
        figure(result, f"startup.{key}", [w[key] for w in warm], higher_is_better=False)
    figure(result, "startup.cli_first_tick_s", cli, higher_is_better=False)
    result["startup.renderer_s"] = round(warm[-1]["renderer_s"], 3)
    result["startup.cold_first_tick_s"] = round(cold["first_tick_s"], 3)
    result["startup.first_tick_warmed_renderer_s"] = round(before["first_tick_s"], 3)
    result["startup.rounds"] = ROUNDS
    print(json.dumps(result))


if __name__ == "__main__":
    main()
