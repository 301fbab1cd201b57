"""Side by side in one process: the particle filter and the laser of two checkouts, CPU.

Usage::

    python tools/ab_filter_cpu.py BASE_CHECKOUT [NEW_CHECKOUT] [--rounds N]

The mission-level comparison (``tools/ab_mission_cpu.py``) times whole
tick loops, whose CPU varies by several per cent from run to run on a
shared machine; this one times only the two parts it loads from each
checkout (``skills/lib/mcl.py`` and ``framework/sim/laser.py``, the rest
of ``reparto`` this interpreter's), in one process, rounds interleaved,
in ``time.process_time``:

* the filter: 399 scans of a tracking run on the seed-0 delivery's map
  (2000 particles, 60 beams: predict, spread, correct, estimate, the
  cluster's weight per scan), scans ray-marched on the map along a fixed
  path;
* the laser: 800 scans (240 PhysX raycasts each, with noise) from poses in
  the delivery's SAPIEN scene.

Both sides must give the same numbers (estimates, particles, ranges: bit
for bit), else it exits 1. Prints one JSON object: per part the medians,
their ratio (base / new: above 1, the new code is cheaper), each round's
ratio and their median (a neighbour's burst hits one round, not both
sides), and the milliseconds saved per scan. numba's kernels are compiled
into a cache of this run's own (the loaded modules' names are not the
checkouts'), before the clock starts: ~20 s more at start.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _checkout import named_checkout  # tools/, this script's folder

HERE = Path(__file__).resolve().parents[1]
MISSION = HERE / "missions" / "deliver_parcel.yaml"


def _load(name: str, path: Path, package: str):
    """The module at ``path`` under a name of its own, its relative imports
    resolved in ``package`` (this interpreter's ``reparto``)."""
    spec = importlib.util.spec_from_file_location(f"{package}.{name}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def _interleaved(fns: dict, rounds: int) -> tuple[dict, bool]:
    """CPU seconds of each side's runs, the order alternating round by
    round, and whether every run gave the same result."""
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    results = []
    for r in range(rounds):
        for k in list(fns) if r % 2 == 0 else list(fns)[::-1]:
            t = time.process_time()
            results.append(fns[k]())
            cpu[k].append(time.process_time() - t)
    return cpu, all(x == results[0] for x in results)


def _figures(cpu: dict, scans: int) -> dict:
    base, new = statistics.median(cpu["base"]), statistics.median(cpu["new"])
    return {
        "base_s": round(base, 4),
        "new_s": round(new, 4),
        "ratio_base_over_new": round(base / new, 4),
        "round_ratios": [round(b / n, 4) for b, n in zip(cpu["base"], cpu["new"])],
        "median_round_ratio": round(statistics.median(b / n for b, n in zip(cpu["base"], cpu["new"])), 4),
        "saved_ms_per_scan": round((base - new) / scans * 1e3, 4),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="?", default=str(HERE))
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args(argv)
    if args.rounds < 1:
        print(f"--rounds:1:1: error: at least one round, not {args.rounds}", file=sys.stderr)
        return 2
    sides = {
        side: named_checkout(getattr(args, side), "skills/lib/mcl.py", "framework/sim/laser.py")
        for side in ("base", "new")
    }
    with tempfile.TemporaryDirectory() as cache:
        os.environ["NUMBA_CACHE_DIR"] = cache  # read when numba is first imported, below
        return _compare(sides, args.rounds)


def _compare(sides: dict[str, Path], rounds: int) -> int:
    from reparto.framework.launch import prepare
    from reparto.framework.world import Pose2D

    mcl = {k: _load(f"_ab_mcl_{k}", p / "skills" / "lib" / "mcl.py", "reparto.skills.lib") for k, p in sides.items()}
    laser = {
        k: _load(f"_ab_laser_{k}", p / "framework" / "sim" / "laser.py", "reparto.framework.sim")
        for k, p in sides.items()
    }
    run = prepare(MISSION, seed=0)
    backend = run.make_backend(warm_renderer=False)
    try:
        occ = backend.world.site().map
        angles = np.linspace(-2 * np.pi / 3, 2 * np.pi / 3, 240)
        path = [Pose2D(3.0 + 0.02 * k, 3.0 + 0.005 * k, 0.3 + 0.004 * k) for k in range(400)]
        rng = np.random.default_rng(0)
        ref = mcl["base"]
        sel = np.linspace(0, 239, 60).round().astype(int)
        scans = []
        for pose in path:
            r = ref.simulate_scan(occ, pose, angles, 5.6) + rng.normal(0.0, 0.01, 240)
            scans.append(ref.scan_endpoints_base(r[sel], angles[sel], Pose2D(0.0, 0.0, 0.0), 0.02, 5.6))

        def track(mod):
            pf = mod.ParticleFilter(occ, mod.MCLConfig(particles=2000), seed=4)
            pf.init_local(path[0], 0.1, 0.1)
            out = []
            for k, (bx, by) in enumerate(scans[1:], 1):
                pf.predict(mod.relative_motion(path[k - 1], path[k]))
                pf.spread()
                pf.correct(bx, by)
                est, cov = pf.estimate()
                out.append((est.x, est.y, est.yaw, cov.tobytes(), pf.cluster_weight()))
            return out, pf.particles.tobytes()

        inner = backend._laser
        lasers = {
            k: mod.Laser(inner.system, inner.cfg, inner.T_base_laser, inner.height_m, np.random.default_rng(0))
            for k, mod in laser.items()
        }
        poses = [Pose2D(2.0 + 0.01 * k, 2.0 + 0.004 * k, 0.01 * k) for k in range(800)]

        def scan_all(las):
            las.rng = np.random.default_rng(0)
            return [las.scan(p, 0.0).ranges_m.tobytes() for p in poses]

        for k in sides:  # numba's first dispatch and the caches, off the clock
            track(mcl[k])
            scan_all(lasers[k])
        f_cpu, f_same = _interleaved({k: (lambda m=mcl[k]: track(m)) for k in sides}, rounds)
        l_cpu, l_same = _interleaved({k: (lambda las=lasers[k]: scan_all(las)) for k in sides}, rounds)
    finally:
        backend.close()
    out = {
        "rounds": rounds,
        "filter": _figures(f_cpu, len(scans) - 1),
        "laser": _figures(l_cpu, len(poses)),
        "same_numbers": f_same and l_same,
    }
    print(json.dumps(out))
    return 0 if out["same_numbers"] else 1


if __name__ == "__main__":
    sys.exit(main())
