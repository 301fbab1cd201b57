"""The ground-truth boundary, without the simulator: what a skill holds
reaches neither the runner nor the backend nor its truth, and no skill's
source reaches into private attributes. (The SAPIEN world's side is
``tests/sim/test_world.py::test_no_reference_chain_leads_from_the_world_to_the_simulator``.)"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from reparto.framework.mission import parse_mission
from reparto.framework.narrow_world import WORLD_METHODS, NarrowWorld, narrow
from reparto.framework.reach import find_path
from reparto.framework.registry import Registry
from reparto.framework.runner import Runner
from reparto.framework.skill import Skill, Status

SKILLS_DIR = Path(__file__).resolve().parents[2] / "skills"

WORLD_INTERFACE = (
    "time_s",
    "site",
    "robot",
    "set_wheel_speeds",
    "set_base_twist",
    "odometry",
    "laser_scan",
    "set_arm_targets",
    "set_gripper_width",
    "joint_states",
    "capture_frame",
)
"""The skill API. A method added to framework/world.py's World is a change
of what every skill may know: review it, then update this list."""


class Secret:
    """Stands for the truth: nothing a skill holds may lead here."""

    def robot_pose(self):
        return (1.0, 2.0, 0.0)


class HarmlessWorld:
    """Answers every World call with constants; refers to nothing."""

    def time_s(self):
        return 0.0

    def site(self):
        return None

    def robot(self):
        return None

    def set_wheel_speeds(self, w):
        pass

    def set_base_twist(self, t):
        pass

    def odometry(self):
        return None

    def laser_scan(self):
        return None

    def set_arm_targets(self, q):
        pass

    def set_gripper_width(self, w):
        pass

    def joint_states(self):
        return None

    def capture_frame(self):
        return None


class FakeBackend:
    def __init__(self):
        self.truth = Secret()
        self.world = narrow(HarmlessWorld())

    def step(self, dt_s):
        pass

    def close(self):
        pass


class Probe(Skill):
    """Walks everything it holds (itself: world, tree, clock, blackboard) once."""

    name = "probe"
    found: list = []

    def on_tick(self):
        forbidden = lambda o: isinstance(o, (Secret, FakeBackend, Runner))  # noqa: E731
        Probe.found.append(find_path(self, forbidden))
        return Status.SUCCESS


def test_the_world_interface_is_what_skills_may_use():
    assert WORLD_METHODS == WORLD_INTERFACE


def test_a_narrow_world_has_exactly_the_interface_and_is_frozen():
    w = narrow(HarmlessWorld())
    assert {n for n in dir(w) if not (n.startswith("__") and n.endswith("__"))} == set(WORLD_INTERFACE)
    assert not hasattr(w, "__dict__")
    with pytest.raises(AttributeError):
        w.true_pose = lambda: None
    with pytest.raises(AttributeError):
        w.time_s = lambda: 42.0
    with pytest.raises(TypeError, match="not in the interface: true_pose"):
        NarrowWorld(**{n: getattr(w, n) for n in WORLD_METHODS}, true_pose=lambda: None)
    with pytest.raises(TypeError, match="missing capture_frame"):
        NarrowWorld(**{n: getattr(w, n) for n in WORLD_METHODS if n != "capture_frame"})


def test_nothing_a_running_skill_holds_leads_to_the_runner_backend_or_truth():
    mission = parse_mission(
        "mission: t\ntree:\n  timeout:\n    seconds: 10\n    child:\n"
        "      sequence: {children: [{wait: {seconds: 0.2}}, {probe: {}}]}\n"
    )
    Probe.found = []
    outcome = Runner(mission, Registry({"probe": Probe}), FakeBackend()).run()
    assert (outcome.status, outcome.reason, Probe.found) == ("SUCCESS", "", [None])


class LeakyClock:
    """A clock that keeps the runner, as the bound ``runner.now_s`` once did."""

    def __init__(self, runner):
        self.runner, self.tick, self.dt_s = runner, 0, runner.dt_s

    def __call__(self):
        return self.tick * self.dt_s


def test_the_probe_finds_a_path_when_there_is_one():
    """A clock holding the runner leads from a skill, up the tree, to the backend."""
    mission = parse_mission("mission: t\ntree: {sequence: {children: [{wait: {seconds: 0.1}}, {probe: {}}]}}\n")
    Probe.found = []
    runner = Runner(mission, Registry({"probe": Probe}), FakeBackend())
    runner.clock = LeakyClock(runner)
    assert runner.run().status == "SUCCESS"
    assert Probe.found[0] is not None and "clock" in Probe.found[0]


# --------------------------------------------------------------------------- the skills' sources

INTROSPECTION = {
    "__self__",
    "__func__",
    "__closure__",
    "__globals__",
    "__dict__",
    "__wrapped__",
    "__code__",
    "__getattribute__",
    "f_back",
    "f_locals",
    "f_globals",
    "tb_frame",
    "cell_contents",
}
FORBIDDEN_IMPORTS = ("gc", "inspect", "ctypes", "reparto.framework.sim", "reparto.framework.runner", "sapien")


def private_reaches(source: str, filename: str) -> list[str]:
    """Where ``source`` reads a private attribute of an object other than
    ``self``/``cls``, uses introspection that walks around an interface, or
    imports what a skill has no business with; as ``file:line: what``."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Attribute):
            owner = node.value.id if isinstance(node.value, ast.Name) else None
            if node.attr in INTROSPECTION or node.attr == "_getframe":
                found.append(f"{filename}:{node.lineno}: .{node.attr}")
            elif node.attr.startswith("_") and not node.attr.startswith("__") and owner not in ("self", "cls"):
                found.append(f"{filename}:{node.lineno}: {ast.unparse(node)}")
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("getattr", "setattr", "vars")
        ):
            target = node.args[0] if node.args else None
            own = isinstance(target, ast.Name) and target.id in ("self", "cls")
            root = target
            while isinstance(root, ast.Attribute):
                root = root.value
            rooted_in_self = isinstance(root, ast.Name) and root.id in ("self", "cls")
            names = [a.value for a in node.args[1:2] if isinstance(a, ast.Constant) and isinstance(a.value, str)]
            private = any(n.startswith("_") for n in names) and not own
            dynamic = bool(node.args[1:]) and not names and not rooted_in_self
            if (node.func.id == "vars" and not own) or private or dynamic:
                found.append(f"{filename}:{node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            for name in names:
                relative = isinstance(node, ast.ImportFrom) and node.level > 0
                full = "reparto." + name if relative and name.startswith("framework") else name
                if any(full == f or full.startswith(f + ".") for f in FORBIDDEN_IMPORTS):
                    found.append(f"{filename}:{node.lineno}: import {full}")
    return found


def test_no_skill_reaches_into_private_attributes_or_the_backend():
    files = sorted(SKILLS_DIR.rglob("*.py"))
    assert len(files) >= 8
    found = [hit for f in files for hit in private_reaches(f.read_text(), str(f.relative_to(SKILLS_DIR.parent)))]
    assert found == []


@pytest.mark.parametrize(
    "line",
    [
        "self.world._SimWorld__b.truth.robot_pose()",
        "world._port",
        "self.world.odometry.__self__",
        "getattr(world, '_b')",
        "getattr(world, name)",
        "vars(self.world)",
        "import gc",
        "from reparto.framework.sim import backend",
        "from ..framework.sim.backend import SimBackend",
        "import sys; sys._getframe(1).f_locals",
    ],
)
def test_the_source_check_catches(line):
    assert private_reaches(line, "skills/x.py")


def test_the_source_check_allows_a_skills_own_state():
    assert private_reaches("self._route = []\ncls._cache = {}\nx = self.world.odometry().pose\n", "skills/x.py") == []
