"""Side by side, in instructions: the simulation's step and telemetry, two checkouts.

Usage::

    python tools/ir_step_cost.py BASE_CHECKOUT [NEW_CHECKOUT] [--steps N]

The simulation's own Python around PhysX (the substeps' loop, the odometry,
the laser's casts, the readings and the telemetry) is a few per cent of a
mission's CPU, less than two missions' CPU differ by on a shared machine;
an instruction count repeats. For each checkout this builds the seed-0
delivery's backend and drives it with a scripted command each tick (a base
twist every tick, an arm target every third), the telemetry read as the
log reads it (its poses every other tick, /tf's rate) and the truth's pose
after each step (as the grader reads it), under valgrind's cachegrind,
once for 20 steps and once for ``20 + N``: the difference over ``N`` is
the instructions a step, start-up and imports left out (garbage
collection off, one BLAS thread, a fixed hash seed; one native run first
fills the caches a first run in a new path fills). Each count is split
into PhysX's own functions (``physx::``, the same work on both sides when
the runs are the same) and the rest, whose ratio says what changed. Both
sides must end in the same pose, else it exits 1. Needs ``valgrind``.
Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from _cachegrind import cachegrind, env, have_valgrind, package_dir  # tools/, this script's folder
from _checkout import named_checkout

HERE = Path(__file__).resolve().parents[1]
FIRST_STEPS = 20

_STEPS = """
import gc, sys
from pathlib import Path
import numpy as np
from reparto.framework.launch import prepare
from reparto.framework.world import BodyTwist
backend = prepare(Path("missions/deliver_parcel.yaml"), seed=0).make_backend(warm_renderer=False)
world = backend.world
gc.disable()
for k in range(int(sys.argv[1])):
    world.set_base_twist(BodyTwist(0.2, 0.05 * np.sin(k / 7), 0.3 * np.cos(k / 11)))
    if k % 3 == 0:
        world.set_arm_targets(np.array([0.1 * np.sin(k / 5), 0.2, -0.3, 0.1, 0.0]))
    telemetry = backend.telemetry()
    if k % 2 == 0:
        telemetry.link_poses_true.read(), telemetry.object_poses_true.read()
    backend.step(0.05)
    pose = backend.truth.robot_pose()
print(repr((pose, world.joint_states().gripper_width_m)))
"""


def split_counts(cachegrind_out: str) -> tuple[int, int]:
    """(all instructions, those in PhysX's functions) of a cachegrind file."""
    total = physx = 0
    in_physx = False
    for line in cachegrind_out.splitlines():
        if line.startswith("fn="):
            in_physx = "physx::" in line
        elif line[:1].isdigit():
            ir = int(line.split()[1])
            total += ir
            if in_physx:
                physx += ir
    return total, physx


def count(checkout: Path, pkg_dir: Path, steps: int, out_file: Path) -> tuple[int, int, str]:
    """(instructions, PhysX's instructions, the final state) of ``steps`` steps in ``checkout``."""
    out = cachegrind(checkout, pkg_dir, _STEPS, str(steps), out_file=out_file)
    if out.returncode != 0 or not re.search(r"I\s+refs:", out.stderr):
        raise RuntimeError(f"{checkout}: the steps failed:\n{out.stderr[-3000:]}")
    total, physx = split_counts(out_file.read_text())
    return total, physx, out.stdout.strip().splitlines()[-1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="?", default=str(HERE))
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args(argv)
    if args.steps < 10:
        print(f"--steps:1:1: error: at least 10 steps, not {args.steps}", file=sys.stderr)
        return 2
    sides = {side: named_checkout(getattr(args, side), "framework/sim/backend.py") for side in ("base", "new")}
    if not have_valgrind():
        return 2
    figures: dict = {"steps": args.steps}
    finals = set()
    with tempfile.TemporaryDirectory() as tmp:
        for k, path in sides.items():
            pkg = package_dir(tmp, k, path)
            # once natively first: a first run in a fresh path fills caches (numba's, the
            # bytecode) at tens of billions of instructions under valgrind, and only once
            subprocess.run([sys.executable, "-c", _STEPS, "1"], cwd=path, env=env(pkg), capture_output=True, check=True)
            short, long = (
                count(path, pkg, n, Path(tmp) / f"{k}.{n}.cg") for n in (FIRST_STEPS, FIRST_STEPS + args.steps)
            )
            finals.add(long[2])
            per_step = (long[0] - short[0]) / args.steps
            physx = (long[1] - short[1]) / args.steps
            figures[k] = {
                "instructions_per_step": round(per_step),
                "physx": round(physx),
                "outside_physx": round(per_step - physx),
            }
            print(f"{k}: {figures[k]}", file=sys.stderr, flush=True)
    for measure in ("instructions_per_step", "outside_physx"):
        figures[f"{measure}_base_over_new"] = round(figures["base"][measure] / figures["new"][measure], 4)
    figures["same_final_state"] = len(finals) == 1
    print(json.dumps(figures))
    return 0 if len(finals) == 1 else 1


if __name__ == "__main__":
    sys.exit(main())
