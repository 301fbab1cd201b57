"""The framework names no skill and no robot (docs/architecture.md, Boundaries).

The rule, checked over every Python file of ``framework/`` except
``framework/sim/`` (the one World backend the framework ships: the robot's
own code):

* no string literal used as a key or a name (a call's argument, a
  comparison's operand, a subscript, an assigned value) *equals* the name of
  a shipped skill or of a blackboard port a shipped skill declares
  (``bb.get("robot_pose_est")``, ``n.skill == "plan_route"``): the framework
  finds data by port kind and skills through the registry; nor a port
  kind's name outside framework/kinds.py (elsewhere ``kinds.ROUTE``, so a
  kind named like a port, ``route``, cannot hide a key looked up by name);
  a dict display's keys are the framework's own data-model fields
  (the viewer's ``{"route": [...]}``) and are not looked up;
* no identifier, and no string literal, *contains* a robot's or an
  algorithm's name: ``youbot``, ``aruco``, ``astar`` / ``a*``
  (case-insensitive);
* comments and docstrings are free: they may explain with an example.

And a robot's names stay in its description: no string literal in
``framework/`` (outside ``framework/sim/``) or in ``skills/`` equals a link
or joint name of a shipped robot's URDF or a frame its ``robot.yaml``
names (``"base_link"``, ``"wrist_camera_optical"``), nor is a prefix that
picks out several of its links (``"arm_"``): the log takes its frame names
from :class:`~reparto.framework.robot.RobotFrames`, the skills take joint
names from ``World.robot()``.

Skill and port names come from the installed ``reparto.skills`` entry
points, so a new shipped skill is covered without editing this test.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest
from reparto.framework.kinds import KINDS
from reparto.framework.registry import installed
from reparto.framework.robot import load_robot, shipped_robots
from reparto.framework.skill import FAILURE_PORT

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "framework"
BACKEND = CORE / "sim"
SKILLS = ROOT / "skills"
ROBOT_WORDS = re.compile(r"youbot|aruco|astar|a\*", re.IGNORECASE)


def shipped_names() -> set[str]:
    """The shipped skills' names and every port name they declare (not the
    framework's own failure port, which the base class gives every skill)."""
    names: set[str] = set()
    for name, cls in installed().skills.items():
        if cls.__module__.startswith("reparto.skills"):
            names |= {name, *cls.reads, *cls.writes} - {FAILURE_PORT}
    return names


def _docstring_lines(tree: ast.AST) -> set[int]:
    """Line numbers where a docstring (or an attribute's string comment) starts."""
    lines = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if not isinstance(body, list):
            continue
        for stmt in body:
            if (
                isinstance(stmt, ast.Expr)
                and isinstance(stmt.value, ast.Constant)
                and isinstance(stmt.value.value, str)
            ):
                lines.add(stmt.lineno)
    return lines


def _strings(node: ast.AST | None):
    """String constants that are ``node`` or the items of a tuple/list/set display it is."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        yield node
    elif isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        for item in node.elts:
            yield from _strings(item)


def used_as_key(tree: ast.AST):
    """String constants used the way a key or a name is used: a call's
    argument, an operand of a comparison (``==``, ``in``), a subscript, an
    assigned value (a dict display's keys are field names of the
    framework's own data model, not looked up)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            for arg in [*node.args, *(k.value for k in node.keywords)]:
                yield from _strings(arg)
        elif isinstance(node, ast.Compare):
            for operand in [node.left, *node.comparators]:
                yield from _strings(operand)
        elif isinstance(node, ast.Subscript):
            yield from _strings(node.slice)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            yield from _strings(node.value)


def violations(source: str, forbidden: set[str], where: str = "<src>") -> list[str]:
    """``where:line: what`` for each use of a skill, port or robot name in code."""
    tree = ast.parse(source)
    docs = _docstring_lines(tree)
    out = []
    for n in used_as_key(tree):
        if n.value in forbidden:
            out.append(f"{where}:{n.lineno}: {n.value!r} used as a key: a shipped skill's or port's (or a kind's) name")
    for n in ast.walk(tree):
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.lineno not in docs:
            if ROBOT_WORDS.search(n.value):
                out.append(f"{where}:{n.lineno}: string {n.value[:60]!r} names a robot or an algorithm")
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.NAME and ROBOT_WORDS.search(tok.string):
            out.append(f"{where}:{tok.start[0]}: identifier {tok.string!r} names a robot or an algorithm")
    return sorted(set(out))


def forbidden_in(path: Path) -> set[str]:
    """What ``path`` may not use as a key: the shipped names, and the kind
    names anywhere but framework/kinds.py (elsewhere: ``kinds.ROUTE``)."""
    if path == CORE / "kinds.py":
        return shipped_names() - set(KINDS)
    return shipped_names() | set(KINDS)


def robot_names() -> tuple[set[str], list[str]]:
    """Every shipped robot's URDF link and joint names and the frames its
    description names; and its link names alone (for the prefix rule)."""
    import xml.etree.ElementTree as ET

    names: set[str] = set()
    links: list[str] = []
    for name in shipped_robots():
        robot = load_robot(name)
        root = ET.parse(robot.urdf).getroot()
        links += [str(e.get("name")) for e in root.iter("link")]
        names |= {str(e.get("name")) for e in root.iter("joint")}
        if robot.frames is not None:
            f = robot.frames
            names |= {f.base, f.base_est, f.laser, f.armbase, f.camera}
    return names | set(links), links


def robot_name_violations(source: str, names: set[str], links: list[str], where: str = "<src>") -> list[str]:
    """``where:line: what`` for each string literal that is a robot's link,
    joint or frame name, or a prefix of several of its links (docstrings free)."""
    tree = ast.parse(source)
    docs = _docstring_lines(tree)
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.lineno not in docs:
            v = n.value
            if v in names:
                out.append(f"{where}:{n.lineno}: {v!r} is a robot's link, joint or frame name (its description's)")
            elif len(v) >= 3 and v.endswith("_") and sum(link.startswith(v) for link in links) >= 2:
                out.append(f"{where}:{n.lineno}: {v!r} picks a robot's links by prefix")
    return sorted(set(out))


PENDING: dict[Path, str] = {}
"""Files the rule does not hold for yet, each with why (delete the entry with the file)."""


def core_files() -> list[Path]:
    return sorted(p for p in CORE.rglob("*.py") if BACKEND not in p.parents and p not in PENDING)


def test_the_framework_core_names_no_skill_and_no_robot():
    assert {"plan_route", "robot_pose_est", "map_obstacles", "align_with_aruco"} <= shipped_names()
    found = [v for p in core_files() for v in violations(p.read_text(), forbidden_in(p), str(p.relative_to(ROOT)))]
    assert not found, "\n".join(found)


def test_no_robots_link_joint_or_frame_name_in_the_framework_core_or_the_skills():
    names, links = robot_names()
    assert {"base_link", "laser_link", "arm_base", "wrist_camera_optical", "arm_joint_1"} <= names
    files = core_files() + sorted(SKILLS.rglob("*.py"))
    found = [v for p in files for v in robot_name_violations(p.read_text(), names, links, str(p.relative_to(ROOT)))]
    assert not found, "\n".join(found)


@pytest.mark.parametrize(
    "planted",
    [
        'BASE = "base_link"\n',
        'CAMERA = "wrist_camera_optical"\n',
        'tf.append((parent, "laser_link", T))\n',
        'moved = child.startswith(("arm_", "gripper_"))\n',
        'q1 = joints["arm_joint_1"]\n',
    ],
)
def test_a_planted_robot_name_is_found(planted):
    assert robot_name_violations(planted, *robot_names()), planted


@pytest.mark.parametrize(
    "planted",
    [
        'planners = [n for n in nodes if n.skill == "plan_route"]\n',
        'est = bb.get("robot_pose_est")\n',
        'KEY = "map_obstacles"\n',
        'route = blackboard["route"]\n',
        'if kind in ("route", "particles"):\n    pass\n',
        "YOUBOT_FRONT_M = 0.29\n",
        'URDF = "robots/youbot.urdf"\n',
        'KIND = {"dictionary": "ArUco 4x4"}\n',
        "def plan_astar(grid):\n    return grid\n",
    ],
)
def test_a_planted_violation_is_found(planted):
    assert violations(planted, forbidden_in(CORE / "log" / "selection.py")), planted


def test_docstrings_and_comments_may_explain_with_an_example():
    source = (
        '"""Counts replans (e.g. plan_route on the youBot)."""\n'
        "def f(bb):\n"
        '    """Reads the pose (``robot_pose_est`` in the shipped skills)."""\n'
        "    return {'route': bb}  # like align_with_aruco's port: a field of a data model\n"
    )
    assert violations(source, shipped_names()) == []
