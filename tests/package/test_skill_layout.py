"""Skills are independent plugins: a module of skills/ may import the
framework and skills/lib, never a sibling skill. What two skills share lives
in skills/lib (so removing or replacing one skill cannot break another)."""

from __future__ import annotations

import ast
from pathlib import Path

SKILLS = Path(__file__).resolve().parents[2] / "skills"


def sibling_imports(source: str, siblings: set[str]) -> list[tuple[int, str]]:
    """(line, module) for each import in ``source`` (a module of
    ``reparto.skills``, top-level or inside a function) that names one of
    ``siblings``, relatively (``from .pick import``, ``from . import pick``)
    or absolutely (``reparto.skills.pick``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                head = (node.module or "").split(".")[0]
                names = [head] if head else [a.name for a in node.names]
            elif node.level == 0 and (node.module or "").startswith("reparto.skills"):
                rest = node.module.split(".")[2:]
                names = rest[:1] if rest else [a.name for a in node.names]
            else:
                names = []
        elif isinstance(node, ast.Import):
            names = [a.name.split(".")[2] for a in node.names if a.name.startswith("reparto.skills.")]
        else:
            continue
        found += [(node.lineno, n) for n in names if n in siblings]
    return found


def test_no_skill_module_imports_a_sibling_skill():
    modules = {p.stem: p for p in SKILLS.glob("*.py") if p.stem != "__init__"}
    assert {"pick", "place", "plan_route"} <= set(modules)
    bad = [
        f"skills/{name}.py:{line}: imports skills/{other}.py"
        for name, path in sorted(modules.items())
        for line, other in sibling_imports(path.read_text(), set(modules) - {name})
    ]
    assert bad == [], "\n".join(bad)


def test_the_check_finds_each_form_of_sibling_import():
    siblings = {"pick", "align_with_aruco"}
    planted = (
        "from .align_with_aruco import LOOK_Q_RAD\n"
        "from . import pick\n"
        "def f():\n"
        "    from reparto.skills.pick import Pick\n"
        "    import reparto.skills.align_with_aruco\n"
        "from .lib.arm_motion import ArmMotion\n"
        "from reparto.skills.lib import mcl\n"
        "from reparto.framework.skill import Skill\n"
    )
    assert sibling_imports(planted, siblings) == [
        (1, "align_with_aruco"),
        (2, "pick"),
        (4, "pick"),
        (5, "align_with_aruco"),
    ]
