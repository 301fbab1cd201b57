"""``reparto batch BATCH.yaml``: many runs on Ray, graded, summarized."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import Diagnostic, InputError


def add_parser(sub) -> None:
    p = sub.add_parser(
        "batch",
        help="run a batch of missions over seeds, scenes and parameters (on Ray)",
        description="Run every run of a batch file on Ray, grade each by ground truth, and write "
        "runs.parquet/csv, summary.json/md and report.html. Exit 0 if every run "
        "succeeded, 1 if some failed, 2 on bad input, 130 when interrupted.",
    )
    p.add_argument("batch", metavar="BATCH.yaml")
    p.add_argument("-o", "--output", metavar="DIR", help="output directory (default runs/batch-<name>)")
    p.add_argument("--workers", metavar="N", help="worker processes (default: the CPUs of the Ray instance)")
    p.add_argument("--address", metavar="ADDR", help="join a running Ray cluster: 'auto' or HOST:PORT")
    p.add_argument("--resume", action="store_true", help="skip the runs already in DIR and append the rest")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def _workers(text: str | None) -> int | None:
    if text is None:
        return None
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise InputError(Diagnostic("--workers", 1, 1, f"expected a whole number >= 1, got {text!r}"))
    return n


def run(args) -> int:
    import json

    from ..batch.engine import run_batch
    from ..batch.results import percent
    from ..batch.spec import load_batch

    workers = _workers(args.workers)
    spec = load_batch(args.batch)
    out = Path(args.output) if args.output else Path("runs") / f"batch-{spec.name}"
    progress = None if args.quiet or args.json or not sys.stderr.isatty() else _Progress(len(spec.runs()))
    try:
        with progress if progress is not None else _nothing():
            result = run_batch(
                spec,
                out,
                workers=workers,
                address=args.address,
                resume=args.resume,
                on_row=progress.update if progress is not None else None,
            )
    except KeyboardInterrupt:  # a second Ctrl-C while the outputs were written
        print("reparto: interrupted", file=sys.stderr)
        return 130
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        o = summary["overall"]
        lo, hi = o["wilson95"]
        state = "interrupted" if result.interrupted else "done"
        print(
            f"batch '{spec.name}': {state}, {o['successes']}/{o['runs']} succeeded = {percent(o['success_rate'])} "
            f"(Wilson 95 % {percent(lo)} - {percent(hi)})"
            + (f"; {result.skipped} already done" if result.skipped else "")
        )
        for c in summary["failure_causes"][:5]:
            print(f"  x {c['count']:4d}  {c['node']}: {c['reason']}  (e.g. {c['examples'][0]})")
        print(f"  results: {out}/runs.parquet, runs.csv, summary.md")
        print(f"  report:  {out}/report.html")
    return result.exit_code


class _Progress:
    """rich's progress bar: done/total, ETA and the running success rate."""

    def __init__(self, total: int):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self.bar = Progress(
            TextColumn("batch"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            TextColumn("{task.fields[rate]}"),
            transient=False,
        )
        self.task = self.bar.add_task("runs", total=total, rate="")

    def __enter__(self):
        self.bar.__enter__()
        return self

    def __exit__(self, *exc):
        return self.bar.__exit__(*exc)

    def update(self, row: dict, done: int, total: int, successes: int) -> None:
        self.bar.update(self.task, completed=done, total=total, rate=f"success {successes}/{done}")


class _nothing:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False
