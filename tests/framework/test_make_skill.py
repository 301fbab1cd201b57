"""``testing.make_skill``: one skill made and set up as the builder makes a
mission's node, for unit tests that tick it against a fake world."""

from __future__ import annotations

import py_trees
import pytest
from reparto.framework.mission import parse_mission
from reparto.framework.registry import Registry
from reparto.framework.runner import Runner
from reparto.framework.skill import Param, Port, Skill, Status
from reparto.framework.testing import make_skill


class Draw(Skill):
    """Writes one number from its node's generator; counts set-ups."""

    name = "draw"
    params = {"scale": Param(float, 2.0, "factor"), "label": Param(str, doc="required")}
    writes = {"drawn": Port(float, "the number")}

    def setup_skill(self):
        self.setups = getattr(self, "setups", 0) + 1

    def on_tick(self):
        self.bb_set("drawn", self.p.scale * float(self.rng.random()))
        return Status.SUCCESS


pytestmark = pytest.mark.usefixtures("clean_blackboard")


def test_made_skill_is_set_up_with_defaults_and_the_builders_generator():
    mission = parse_mission("mission: m\ntree: {sequence: {children: [{draw: {label: a}}]}}\n")
    reg = Registry()
    reg.register(Draw)
    runner = Runner(mission, reg, None, seed=5, time_limit_s=1.0)
    assert runner.run().status == "SUCCESS"
    in_tree = py_trees.blackboard.Blackboard.get("/drawn")
    py_trees.blackboard.Blackboard.clear()

    skill = make_skill(Draw, None, mission_seed=5, node_id=1, label="a")
    assert skill.setups == 1
    skill.tick_once()
    assert skill.status == Status.SUCCESS
    assert skill.p.scale == 2.0
    assert skill.bb_get("drawn") == in_tree


def test_made_skill_remaps_ports():
    skill = make_skill(Draw, None, ports={"drawn": "other"}, label="a")
    skill.tick_once()
    assert py_trees.blackboard.Blackboard.get("/other") == skill.bb_get("drawn")


@pytest.mark.parametrize("params", [{"label": "a", "scal": 1.0}, {}])
def test_unknown_or_missing_parameters_are_refused(params):
    with pytest.raises(TypeError, match="unknown parameters|missing required"):
        make_skill(Draw, None, **params)
