"""Delivery success rates with their Wilson intervals: the batches
``bench/batches/success_*.yaml``, run through ``reparto batch``'s engine.
::

    python bench/success.py                      # every success_*.yaml (300 deliveries: hours on 2 cores)
    python bench/success.py office_kidnap        # one of them
    python bench/success.py --seeds 3            # each batch's first 3 seeds: a check of the plumbing, not a figure

Each batch runs into ``runs/success/NAME`` with ``--resume``, so an
interrupted run goes on where it stopped (the same seeds give the same runs).
When a batch is complete its summary (runs, successes, rate, Wilson 95 %
interval, failure causes with example runs, mission-time quantiles) is
written to ``bench/results/success/NAME.json`` with what it was measured on
and from which commit; ``bench/make_page.py``'s ``{{TABLE:success}}`` shows
every file there in docs/benchmarks.md. With ``--seeds N`` the runs go to
``runs/success-check/NAME`` and the files to ``runs/success-check/results``
(never over a committed figure); ``make_page.py --success DIR`` reads those.

Not one of ``bench/run_all.py``'s benchmarks (``make bench`` stays minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BATCHES = HERE / "batches"
RESULTS = HERE / "results" / "success"
PREFIX = "success_"
sys.path.insert(0, str(HERE))

from run_all import commit, machine  # noqa: E402


def batch_files() -> dict[str, Path]:
    """NAME -> bench/batches/success_NAME.yaml."""
    return {p.stem[len(PREFIX) :]: p for p in sorted(BATCHES.glob(f"{PREFIX}*.yaml"))}


def _mission_scene(mission_path: str) -> str:
    """The scene a mission names (a batch without ``scenes:`` keeps it)."""
    from reparto.framework.mission import load_mission

    return str(load_mission(mission_path).scene or "?")


def result_record(summary: dict, spec, batch_file: Path, *, workers: int, wall_s: float, load: list) -> dict:
    """What bench/results/success/NAME.json holds: the batch's summary and
    where, when and from what it was measured."""
    try:
        shown_file = str(batch_file.resolve().relative_to(ROOT))
    except ValueError:
        shown_file = str(batch_file)
    return {
        "batch": spec.name,
        "batch_file": shown_file,
        "missions": [Path(m).name for m in spec.missions],
        "scenes": sorted({s or _mission_scene(m) for m in spec.missions for s in spec.scenes}),
        "seeds": [min(spec.seeds), max(spec.seeds)] if spec.seeds else [],
        "summary": summary,
        "_meta": {
            "date": time.strftime("%Y-%m-%d", time.gmtime()),
            "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "workers": workers,
            "wall_s": round(wall_s, 1),
            "load_avg_start": load,
            "machine": machine(),
            **commit(),
        },
    }


def run_one(name: str, path: Path, *, seeds: int | None, workers: int, runs_dir: Path, out_dir: Path) -> dict | None:
    """Run (or finish) one batch and write its record; None if interrupted."""
    import os

    from reparto.framework.batch.engine import run_batch
    from reparto.framework.batch.spec import load_batch

    spec = load_batch(path)
    if seeds is not None:
        spec = dataclasses.replace(spec, seeds=spec.seeds[:seeds])
    load = [round(x, 2) for x in os.getloadavg()]
    t0 = time.perf_counter()
    out = runs_dir / name
    result = run_batch(spec, out, workers=workers, resume=(out / "runs.jsonl").exists())
    wall = time.perf_counter() - t0
    if result.interrupted:
        return None
    summary = json.loads((out / "summary.json").read_text())
    record = result_record(summary, spec, path, workers=workers, wall_s=wall, load=load)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.json").write_text(json.dumps(record, indent=1) + "\n")
    return record


def main(argv: list[str]) -> int:
    files = batch_files()
    ap = argparse.ArgumentParser(description="Run the success-rate batches and keep their summaries.")
    ap.add_argument("names", nargs="*", help=f"batches to run (default all: {', '.join(files)})")
    ap.add_argument("--seeds", type=int, help="only each batch's first N seeds (a check: results go to runs/)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    unknown = [n for n in args.names if n not in files]
    if unknown:
        print(f"success.py: error: no batch {unknown[0]!r} (have: {', '.join(files)})", file=sys.stderr)
        return 2
    if args.seeds is not None and args.seeds < 1:
        print("success.py: error: --seeds must be at least 1", file=sys.stderr)
        return 2
    check = args.seeds is not None
    runs_dir = ROOT / "runs" / ("success-check" if check else "success")
    out_dir = runs_dir / "results" if check else RESULTS
    from reparto.framework.errors import InputError

    try:
        for name in args.names or list(files):
            rec = run_one(name, files[name], seeds=args.seeds, workers=args.workers, runs_dir=runs_dir, out_dir=out_dir)
            if rec is None:
                raise KeyboardInterrupt
            o = rec["summary"]["overall"]
            lo, hi = o["wilson95"]
            print(
                f"{name}: {o['successes']}/{o['runs']} = {o['success_rate']:.3f} "
                f"(Wilson 95 % {lo:.3f}-{hi:.3f}) -> {out_dir / (name + '.json')}"
            )
    except InputError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("success.py: interrupted; run the same command again to go on", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
