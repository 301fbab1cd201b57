"""Side by side, in instructions: the log's selection and pickling of the same ticks, two checkouts.

Usage::

    python tools/ir_log_cost.py BASE_CHECKOUT [NEW_CHECKOUT] [--ticks N]

On a machine shared by several jobs two missions' CPU times differ by
more than the log costs; an instruction count does not. This captures
the seed-0 delivery's ticks once (the tick records, the telemetry with its
poses read, the blackboard; with this checkout, no log), then, for each
checkout, replays ``N`` of them (from tick 200) through its
``TickSelector`` and ``wire.dumps`` (twenty ticks a send, as the
``ProcessRecorder`` does) under valgrind's cachegrind, once with one pass
and once with three: the difference over two passes is the instructions a
tick, start-up and imports left out (garbage collection off, one BLAS
thread, a fixed hash seed: the count repeats to the instruction). It
counts neither the runner's tick record nor the telemetry, and no cache
misses (a mission pays those on top). Needs ``valgrind``. Prints one JSON
object: each side's instructions a tick and base / new.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from _cachegrind import cachegrind, have_valgrind, package_dir  # tools/, this script's folder
from _checkout import named_checkout

HERE = Path(__file__).resolve().parents[1]

_CAPTURE = """
import dataclasses, pickle, sys
from pathlib import Path
from reparto.framework.launch import prepare
from reparto.framework.observer import TickObserver

class Capture(TickObserver):
    def __init__(self):
        self.nodes, self.ticks = [], []
    def on_structure(self, nodes, t_s):
        self.nodes = list(nodes)
    def on_tick(self, record, tel, bb):
        tel = dataclasses.replace(tel, link_poses_true=dict(tel.link_poses_true.items()),
                                  object_poses_true=dict(tel.object_poses_true.items()), new_frames=list(tel.new_frames))
        self.ticks.append((record, tel, dict(bb.items())))

if __name__ == "__main__":
    run = prepare(Path("missions/deliver_parcel.yaml"), seed=0)
    backend = run.make_backend()
    cap = Capture()
    run.run(backend=backend, observers=[cap])
    first, n = 200, int(sys.argv[2])
    with open(sys.argv[1], "wb") as f:
        pickle.dump({"nodes": cap.nodes, "ticks": cap.ticks[first:first + n]}, f)
"""

_REPLAY = """
import gc, pickle, sys
from reparto.framework.log import wire
from reparto.framework.log.selection import TickSelector
with open(sys.argv[1], "rb") as f:
    data = pickle.load(f)
gc.disable()
for _ in range(int(sys.argv[2])):
    select, batch = TickSelector(), []
    select.structure(data["nodes"])
    for record, tel, bb in data["ticks"]:
        batch.append(select(record, tel, bb))
        if len(batch) >= 20:
            wire.dumps(("ticks", batch))
            batch = []
"""


def instructions(checkout: Path, pkg_dir: Path, ticks_file: Path, passes: int) -> int:
    """cachegrind's instruction count of ``passes`` replays in ``checkout``."""
    out = cachegrind(checkout, pkg_dir, _REPLAY, str(ticks_file), str(passes))
    found = re.search(r"I\s+refs:\s+([\d,]+)", out.stderr)
    if out.returncode != 0 or found is None:
        raise RuntimeError(f"{checkout}: the replay failed:\n{out.stderr[-3000:]}")
    return int(found.group(1).replace(",", ""))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="?", default=str(HERE))
    ap.add_argument("--ticks", type=int, default=400)
    args = ap.parse_args(argv)
    if args.ticks < 20:
        print(f"--ticks:1:1: error: at least 20 ticks (one send), not {args.ticks}", file=sys.stderr)
        return 2
    sides = {side: named_checkout(getattr(args, side), "framework/log/wire.py") for side in ("base", "new")}
    if not have_valgrind():
        return 2
    figures: dict = {"ticks": args.ticks}
    with tempfile.TemporaryDirectory() as tmp:
        ticks_file = Path(tmp) / "ticks.pkl"
        subprocess.run([sys.executable, "-c", _CAPTURE, str(ticks_file), str(args.ticks)], cwd=HERE, check=True)
        for k, path in sides.items():
            pkg = package_dir(tmp, k, path)
            one, three = (instructions(path, pkg, ticks_file, n) for n in (1, 3))
            figures[f"{k}_instructions_per_tick"] = round((three - one) / 2 / args.ticks)
            print(f"{k}: {figures[f'{k}_instructions_per_tick']} instructions a tick", file=sys.stderr, flush=True)
    figures["ratio_base_over_new"] = round(
        figures["base_instructions_per_tick"] / figures["new_instructions_per_tick"], 4
    )
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
