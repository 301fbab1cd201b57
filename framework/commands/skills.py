"""``reparto skills``: the installed skills, their parameters, ports and failure codes."""

from __future__ import annotations

import inspect
import json

from ..registry import Registry, installed
from ..schema import skill_summary
from ..skill import FRAMEWORK_FAILURES
from ..terminal import printable


def add_parser(sub) -> None:
    p = sub.add_parser(
        "skills",
        help="list installed skills with their parameters and blackboard ports",
        description="The skills installed through the 'reparto.skills' entry points: each "
        "one's parameters (type, unit, default, range) and the blackboard keys "
        "it reads and writes, and the codes it fails with.",
    )
    p.add_argument("name", nargs="?", help="show one skill only")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="machine-readable output (docs/cli.md)")
    out.add_argument(
        "--failures", action="store_true", help="the failure codes as a Markdown table (docs/skills.md holds it)"
    )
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
    if args.failures:
        for line in failure_table(reg, names).splitlines():
            print(printable(line))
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
        print(printable("    fails: " + ", ".join(cls.failure_codes())))
    for n, err in sorted(reg.broken.items()):
        print(printable(f"{n}  BROKEN: {err}"))
    return 0


def failure_table(registry: Registry, names: list[str] | None = None) -> str:
    """The failure codes of ``names`` (default: every installed skill) as a
    Markdown table, one row per code, then the codes every skill shares."""
    lines = ["| skill | code | when |", "|---|---|---|"]
    for n in names or registry.names():
        lines += [f"| `{n}` | `{code}` | {when} |" for code, when in registry[n].failures.items()]
    lines += [f"| every skill | `{code}` | {when} |" for code, when in FRAMEWORK_FAILURES.items()]
    return "\n".join(lines) + "\n"
