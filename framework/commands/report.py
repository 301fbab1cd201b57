"""``reparto report LOG``: the post-mortem of a recorded run (HTML or Markdown)."""

from __future__ import annotations

import argparse
import sys

from ..errors import Diagnostic, InputError
from ..terminal import printable


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "report",
        help="write the post-mortem of a recorded run (HTML page or Markdown)",
        description="Outcome, failure chain, per-skill timeline with retries, localization error, "
        "trajectory over the map and counts, from the log alone.",
    )
    p.add_argument("log", help="the run's log.mcap (or its run folder)")
    p.add_argument(
        "-o",
        "--output",
        metavar="PATH",
        help="where to write (default: LOG.report.html beside the log for html, stdout for md)",
    )
    p.add_argument("--format", choices=("html", "md"), default="html", help="html (default) or md")
    p.add_argument(
        "--json", action="store_true", help="print the post-mortem's figures as JSON on stdout instead (docs/cli.md)"
    )
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..log.paths import report_path_for
    from ..log.reader import LogReader, damage_as_input_error
    from ..log.report import build_report

    with LogReader(args.log) as log:
        try:
            with damage_as_input_error(log.path):
                if args.json:
                    import json

                    from ..log.report import analyse, report_json

                    print(json.dumps(report_json(analyse(log)), indent=2))
                    return 0
                text = build_report(log, args.format)
        finally:  # last: reading may have met damage on the way
            for w in log.warnings:
                print(printable(w), file=sys.stderr)
        log_path = log.path
    out = args.output
    if out is None and args.format == "html":
        out = str(report_path_for(log_path))
    if out is None or out == "-":
        sys.stdout.write(printable(text, multiline=True) if args.format == "md" else text)
        return 0
    try:
        with open(out, "w", encoding="utf-8", errors="backslashreplace") as f:
            f.write(text)
    except OSError as e:
        raise InputError(Diagnostic(out, 1, 1, f"cannot write report: {e.strerror}")) from None
    print(printable(f"wrote {out}"))
    return 0
