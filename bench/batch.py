"""``reparto batch`` against a loop of ``reparto run`` processes.

* ``batch.speedup_vs_sequential_cli``: ``deliver_parcel`` over seeds
  0..N-1 (N = ``REPARTO_BENCH_BATCH_SEEDS``, default 20), once as a loop of
  N ``reparto run --seed i --log ... --no-report`` processes, one after the
  other, and once as ``reparto batch --workers 2`` with every log kept; the
  same runs, logs written both ways, on the same machine in the same
  script; the ratio of the two wall times (start-up included in both).
* ``batch.per_run_overhead_s``: median over the batch's runs of the run's
  wall time in its worker minus its own tick-loop time (building the world,
  opening the log, the final grades; the mission is loaded and validated
  once per variant and worker). Worker start-up is apart
  (``batch.warm_up_s``), and so is the driver's share (Ray's start, the
  tables and report at the end), which the speedup includes.
* ``batch.worker_max_rss_mb``: the largest resident size of a worker, for
  sizing a cluster.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MISSION = REPO / "missions" / "deliver_parcel.yaml"
SEEDS = int(os.environ.get("REPARTO_BENCH_BATCH_SEEDS", "20"))
REPARTO = [sys.executable, "-m", "reparto.framework.cli"]


def sequential_cli(tmp: Path) -> tuple[float, list[str]]:
    t0 = time.perf_counter()
    statuses = []
    for seed in range(SEEDS):
        res = subprocess.run(
            REPARTO
            + [
                "run",
                str(MISSION),
                "--seed",
                str(seed),
                "--log",
                str(tmp / f"cli{seed}.mcap"),
                "--no-report",
                "--json",
            ],
            capture_output=True,
            text=True,
            cwd=REPO,
        )
        statuses.append(json.loads(res.stdout)["status"] if res.returncode in (0, 1) else f"exit {res.returncode}")
    return time.perf_counter() - t0, statuses


def batch(tmp: Path) -> tuple[float, dict, list[dict]]:
    spec = tmp / "bench.yaml"
    spec.write_text(
        f"batch: bench\nmission: {MISSION}\nseeds: 0..{SEEDS - 1}\nkeep_logs: all\n"
        'expect:\n  delivered: [{parcel: "${parcel}", table: "${dropoff}"}]\n'
    )
    out = tmp / "batch"
    t0 = time.perf_counter()
    res = subprocess.run(
        REPARTO + ["batch", str(spec), "-o", str(out), "--workers", "2", "--quiet"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    wall = time.perf_counter() - t0
    if res.returncode not in (0, 1):
        raise SystemExit(f"reparto batch failed ({res.returncode}): {res.stderr[-2000:]}")
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    return wall, json.loads((out / "summary.json").read_text()), rows


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        seq_s, seq_status = sequential_cli(tmp)
        batch_s, summary, rows = batch(tmp)
    overhead = [r["wall_s"] - r["tick_wall_s"] for r in rows if r["status"] not in ("CRASHED", "HUNG")]
    print(
        json.dumps(
            {
                "batch": {
                    "speedup_vs_sequential_cli": round(seq_s / batch_s, 2),
                    "sequential_cli_wall_s": round(seq_s, 1),
                    "batch_wall_s": round(batch_s, 1),
                    "runs": SEEDS,
                    "workers": 2,
                    "per_run_overhead_s": round(statistics.median(overhead), 3) if overhead else None,
                    "per_run_overhead_s_range": [round(min(overhead), 3), round(max(overhead), 3)]
                    if overhead
                    else None,
                    "warm_up_s": summary.get("warm_up_s"),
                    "worker_max_rss_mb": round(max(r.get("worker_max_rss_mb", 0.0) for r in rows), 0) if rows else None,
                    "batch_successes": summary["overall"]["successes"],
                    "sequential_successes": seq_status.count("SUCCESS"),
                    "batch_statuses": summary["statuses"],
                }
            }
        )
    )


if __name__ == "__main__":
    sys.exit(main())
