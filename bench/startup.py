"""Start-up of a run: from process start to the mission's first tick.

What ``reparto run missions/deliver_parcel.yaml`` does before its first
tick, in a fresh process, split into phases measured on the system-wide
monotonic clock (so the interpreter's own start counts):

- ``imports_s``: interpreter start and the CLI's imports;
- ``validation_s``: loading the skills, the mission and its scene, checks;
- ``world_s``: the simulated world (SAPIEN's import, the scene, the robot),
  then the log writer's process (its imports, the file opened) and the
  tree's build;
- ``tick_s``: the first tick itself (localization's set-up, numba's import);

``first_tick_s`` is their sum, measured twice: the first run (``cold``)
fills the OS file cache and numba's cache, the second (``first_tick_s``,
the goal's figure) is the warm machine a user has after one run.
``renderer_s`` is what the renderer's first frame costs (lavapipe compiles
its pipelines); ``reparto run`` no longer pays it before the first tick but
at the mission's first camera frame. ``first_tick_warmed_renderer_s`` is a
third start in the same run the way it was before (the renderer warmed
while the world is built), for the ratio.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MISSION = REPO / "missions" / "deliver_parcel.yaml"

CHILD = r"""
import json, sys, time
t = {"imports": time.monotonic()}
import reparto.framework.cli
from reparto.framework.commands import run as run_command
from reparto.framework.launch import prepare
from reparto.framework.observer import TickObserver
t["imports"] = time.monotonic()
mission_run = prepare(sys.argv[1], seed=0)
t["validation"] = time.monotonic()

class Phases(TickObserver):
    needs_telemetry = False
    def on_structure(self, nodes, t_s):
        t.setdefault("world", time.monotonic())
    def on_tick(self, record, telemetry, blackboard):
        t.setdefault("tick", time.monotonic())

outcome = mission_run.run(log=sys.argv[2], observers=[Phases()], time_limit_s=0.05,
                          warm_renderer=sys.argv[3] == "warm")
renderer_s = mission_run.make_backend(warm_renderer=False).warm_up_renderer()  # the run closed its world
print(json.dumps({"t": t, "renderer_s": renderer_s, "status": outcome.status}))
"""

PHASES = ("imports", "validation", "world", "tick")


def one_start(tmp: str, renderer: str = "lazy") -> dict:
    """One fresh process; its phases in seconds."""
    t0 = time.monotonic()
    res = subprocess.run(
        [sys.executable, "-c", CHILD, str(MISSION), str(Path(tmp) / f"log{t0}.mcap"), renderer],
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
        phases[f"{name}_s"] = round(marks[name] - prev, 3)
        prev = marks[name]
    phases["first_tick_s"] = round(marks["tick"] - t0, 3)
    phases["renderer_s"] = round(out["renderer_s"], 3)
    return phases


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cold = one_start(tmp)
        warm = one_start(tmp)
        before = one_start(tmp, "warm")
    result = {f"startup.{k}": v for k, v in warm.items()}
    result["startup.cold_first_tick_s"] = cold["first_tick_s"]
    result["startup.first_tick_warmed_renderer_s"] = before["first_tick_s"]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
