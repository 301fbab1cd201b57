"""``reparto skills``: the installed skills, their parameters and ports."""

from __future__ import annotations

import inspect
import json

from ..registry import installed
from ..schema import skill_summary
from ..terminal import printable


def add_parser(sub) -> None:
    p = sub.add_parser(
        "skills",
        help="list installed skills with their parameters and blackboard ports",
        description="The skills installed through the 'reparto.skills' entry points: each "
        "one's parameters (type, unit, default, range) and the blackboard keys "
        "it reads and writes.",
    )
    p.add_argument("name", nargs="?", help="show one skill only")
    p.add_argument("--json", action="store_true", help="machine-readable output (docs/cli.md)")
    p.set_defaults(func=run)


def run(args) -> int:
    reg = installed()
    names = [args.name] if args.name else reg.names()
    if args.name and args.name not in reg:
        from ..errors import UsageError
        from ..mission import suggest

        raise UsageError(
            f"no skill named '{args.name}'", suggest(args.name, reg.names()) or "installed: " + ", ".join(reg.names())
        )
    if args.json:
        print(json.dumps({n: skill_summary(reg[n]) for n in names}, indent=2, default=str))
        return 0
    for n in names:
        cls = reg[n]
        doc = inspect.getdoc(cls) or ""
        print(printable(f"{n}  ({cls.__module__}.{cls.__qualname__})"))
        if doc:
            print(printable("    " + doc.splitlines()[0]))
        for pname, param in cls.params.items():
            default = "required" if param.required else f"default {param.default!r}"
            rng = "".join(
                [
                    f", >= {param.min:g}" if param.min is not None else "",
                    f", <= {param.max:g}" if param.max is not None else "",
                ]
            )
            unit = f" [{param.unit}]" if param.unit else ""
            print(printable(f"    {pname}: {param.type_name()}{unit}, {default}{rng} - {param.doc}"))
        for kind, ports in (("reads", cls.reads), ("writes", cls.writes)):
            if ports:
                print(printable(f"    {kind}: " + ", ".join(ports)))
    for n, err in sorted(reg.broken.items()):
        print(printable(f"{n}  BROKEN: {err}"))
    return 0
