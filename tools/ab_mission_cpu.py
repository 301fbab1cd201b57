"""Side by side: the tick loop's CPU seconds of one warm mission run, two checkouts.

Usage::

    python tools/ab_mission_cpu.py BASE_CHECKOUT [NEW_CHECKOUT] [--rounds N]
        [--mission missions/deliver_parcel.yaml] [--seed 0]

Each round runs the mission once per checkout (the order alternating round
by round), each in a fresh process of this interpreter with ``reparto``
imported from that checkout, without a log, the renderer warmed before the
loop; it times the loop (``Runner.run``) in ``time.process_time`` (CPU of
all the process's threads: a shared machine's neighbours add wall time to
whichever side they hit, less CPU) and in ``time.thread_time`` of the
loop's thread (the skills and the simulation without the renderer's
threads, whose CPU varies most from run to run). NEW_CHECKOUT defaults to this one; a
checkout is any tree with the repository's layout (a git worktree, or
``git archive REV | tar -x -C DIR``), run with this interpreter's
dependencies. Prints one JSON object: for both measures the medians, their
ratio (base / new: above 1, the new code is cheaper) and each round's ratio. Outcomes must
agree (same seed, same run), else it exits 1.

``--log``: each run is the checkout's own ``bench/mission.py`` ``run_one(seed,
True)`` instead (``missions/deliver_parcel.yaml`` with the log written by a
``ProcessRecorder``, as ``reparto run`` does), and the measures are the
process's CPU in the loop and ``log_tick_cpu_s``: the mission thread's CPU
inside the calls the log adds to a tick (the runner's tick record, the
telemetry, the recorder's ``on_tick``), each part's medians beside.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _checkout import named_checkout  # tools/, this script's folder

HERE = Path(__file__).resolve().parents[1]

_ONE = """
import json, sys, time
from pathlib import Path
from reparto.framework.launch import prepare
run = prepare(Path(sys.argv[1]), seed=int(sys.argv[2]))
backend = run.make_backend(warm_renderer=False)
backend.warm_up_renderer()
cpu, thread, wall = time.process_time(), time.thread_time(), time.perf_counter()
outcome = run.run(backend=backend, observers=[])
print(json.dumps({"cpu_s": time.process_time() - cpu, "main_thread_cpu_s": time.thread_time() - thread,
                  "wall_s": time.perf_counter() - wall,
                  "status": str(outcome.status), "ticks": outcome.ticks, "sim_s": outcome.sim_time_s}))
"""

_ONE_LOG = """
import json, sys
sys.path.insert(0, "bench")
import mission
if __name__ == "__main__":
    r = mission.run_one(int(sys.argv[2]), True)
    print(json.dumps({"cpu_s": r["cpu_s"], "log_tick_cpu_s": sum(r["tick_cpu_s"].values()), "parts": r["tick_cpu_s"],
                      "status": r["status"], "ticks": r["ticks"], "sim_s": r["sim_s"]}))
"""


def run_once(checkout: Path, pkg_dir: Path, mission: str, seed: int, log: bool = False) -> dict:
    """One run in a fresh process importing ``reparto`` from ``checkout``
    (``pkg_dir/reparto`` links to it and leads ``PYTHONPATH``)."""
    env = dict(os.environ, PYTHONPATH=str(pkg_dir))
    out = subprocess.run(
        [sys.executable, "-c", _ONE_LOG if log else _ONE, mission, str(seed)],
        cwd=checkout,
        env=env,
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        raise RuntimeError(f"{checkout}: the run failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="?", default=str(HERE))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--mission", default="missions/deliver_parcel.yaml")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--log", action="store_true", help="with the log: bench/mission.py's run, the log's tick CPU")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        print(f"--rounds:1:1: error: at least one round, not {args.rounds}", file=sys.stderr)
        return 2
    if args.log and args.mission != ap.get_default("mission"):
        print(f"--mission:1:1: error: --log runs bench/mission.py's mission, not {args.mission}", file=sys.stderr)
        return 2
    sides = {side: named_checkout(getattr(args, side), "framework/launch.py") for side in ("base", "new")}
    measures = ("cpu_s", "log_tick_cpu_s") if args.log else ("cpu_s", "main_thread_cpu_s")
    cpu: dict[str, dict[str, list[float]]] = {m: {k: [] for k in sides} for m in measures}
    parts: dict[str, list[dict]] = {k: [] for k in sides}
    outcomes: set = set()
    with tempfile.TemporaryDirectory() as tmp:
        pkgs = {}
        for k, path in sides.items():
            pkgs[k] = Path(tmp) / k
            pkgs[k].mkdir()
            (pkgs[k] / "reparto").symlink_to(path, target_is_directory=True)
        for r in range(args.rounds):
            for k in list(sides) if r % 2 == 0 else list(sides)[::-1]:
                d = run_once(sides[k], pkgs[k], args.mission, args.seed, args.log)
                for m in cpu:
                    cpu[m][k].append(d[m])
                if args.log:
                    parts[k].append(d["parts"])
                outcomes.add((d["status"], d["ticks"]))
                print(f"round {r} {k}: {d}", file=sys.stderr, flush=True)
    figures: dict = {"mission": args.mission, "seed": args.seed, "rounds": args.rounds}
    for m, by_side in cpu.items():
        base, new = statistics.median(by_side["base"]), statistics.median(by_side["new"])
        figures[m] = {
            "base": round(base, 4),
            "new": round(new, 4),
            "ratio_base_over_new": round(base / new, 4),
            "round_ratios": [round(b / n, 4) for b, n in zip(by_side["base"], by_side["new"])],
        }
    if args.log:
        figures["log_tick_cpu_parts_s"] = {
            k: {p: round(statistics.median(r[p] for r in rows), 4) for p in rows[0]} for k, rows in parts.items()
        }
    figures["same_outcome"] = len(outcomes) == 1
    print(json.dumps(figures))
    return 0 if len(outcomes) == 1 else 1


if __name__ == "__main__":
    sys.exit(main())
