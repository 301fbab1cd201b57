"""``reparto show MISSION``: draw the mission's tree (py_trees' display)."""

from __future__ import annotations

import shutil
from pathlib import Path

import py_trees

from ..builder import build
from ..errors import Diagnostic, InputError
from ..registry import installed
from ..terminal import printable
from ..validate import load_and_check


def add_parser(sub) -> None:
    p = sub.add_parser(
        "show",
        help="draw a mission's tree as ascii, Graphviz dot or PNG",
        description="Validate a mission and draw the tree it builds (subtrees expanded, each "
        "node with its parameters), as py_trees' ascii, Graphviz dot or a PNG. "
        "Runs nothing.",
    )
    p.add_argument("mission", metavar="MISSION", help="mission YAML file, or the name of a shipped mission")
    p.add_argument("--format", choices=("ascii", "dot", "png"), default="ascii", help="ascii (default), dot or png")
    p.add_argument("-o", "--output", help="output file (png: default MISSION_NAME.png)")
    p.set_defaults(func=run)


def run(args) -> int:
    mission = load_and_check(args.mission)
    tree = build(mission, installed(), None, lambda: 0.0)
    for info, behaviour in zip(tree.nodes, tree.behaviours):  # names come from the mission: drawn, never obeyed
        behaviour.name = printable(behaviour.name + ports_label(info.ports))
    if args.format == "ascii":
        text = py_trees.display.unicode_tree(tree.root) if _utf8() else py_trees.display.ascii_tree(tree.root)
        print(printable(f"{mission.name}: {mission.description.strip()}".rstrip(": ")))
        print(text.rstrip())
        return 0
    graph = py_trees.display.dot_tree(tree.root, with_blackboard_variables=False)
    if args.format == "dot":
        text = graph.to_string()
        if args.output:
            Path(args.output).write_text(text)
        else:
            print(text)
        return 0
    if shutil.which("dot") is None:
        raise InputError(
            Diagnostic("--format", 1, 1, "png needs Graphviz's 'dot' program", "install it: apt-get install graphviz")
        )
    from ..log.paths import safe_stem

    out = args.output or f"{safe_stem(mission.name)}.png"
    Path(out).write_bytes(graph.create_png())  # type: ignore[attr-defined]  # pydot makes create_* at run time
    print(out)
    return 0


def ports_label(ports: dict[str, str]) -> str:
    """`` [route -> route_out]``: a node's remapped ports, or nothing."""
    return " [" + ", ".join(f"{port} -> {key}" for port, key in sorted(ports.items())) + "]" if ports else ""


def _utf8() -> bool:
    import sys

    return (getattr(sys.stdout, "encoding", "") or "").lower().startswith("utf")
