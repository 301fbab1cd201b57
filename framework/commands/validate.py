"""``reparto validate MISSION...``: check missions without running them."""

from __future__ import annotations

import dataclasses
import json
import sys

from ..errors import InputError
from ..terminal import printable
from ..validate import load_and_check


def add_parser(sub) -> None:
    p = sub.add_parser(
        "validate",
        help="check missions (all errors, file:line:col), run nothing",
        description="Validate mission files against the format, the installed skills and their scenes.",
    )
    p.add_argument("missions", nargs="+", metavar="MISSION", help="mission YAML files, or names of shipped missions")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("--json", action="store_true", help="print one JSON object with every result (docs/cli.md)")
    p.set_defaults(func=run)


def run(args) -> int:
    results = []
    for path in args.missions:
        try:
            mission = load_and_check(path)
        except InputError as exc:
            results.append(
                {"path": path, "ok": False, "mission": None, "errors": [dataclasses.asdict(d) for d in exc.diagnostics]}
            )
            if not args.json:
                for d in exc.diagnostics:
                    print(d, file=sys.stderr)
            continue
        results.append({"path": path, "ok": True, "mission": mission.name, "errors": []})
        if not args.quiet and not args.json:
            print(printable(f"{path}: ok (mission '{mission.name}')"))
    if args.json:
        print(json.dumps({"ok": all(r["ok"] for r in results), "missions": results}, indent=2))
    return 0 if all(r["ok"] for r in results) else 2
