"""``reparto validate MISSION...``: check missions without running them."""

from __future__ import annotations

import sys

from ..errors import InputError
from ..terminal import printable
from ..validate import load_and_check


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="check missions (all errors, file:line:col), run nothing",
                       description="Validate mission files against the format, the installed skills and their scenes.")
    p.add_argument("missions", nargs="+", metavar="MISSION", help="mission YAML files")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.set_defaults(func=run)


def run(args) -> int:
    failed = 0
    for path in args.missions:
        try:
            mission = load_and_check(path)
        except InputError as exc:
            failed += 1
            for d in exc.diagnostics:
                print(d, file=sys.stderr)
            continue
        if not args.quiet:
            print(printable(f"{path}: ok (mission '{mission.name}')"))
    return 2 if failed else 0
