"""Port kinds: the log, the viewer and the run analysis find the route, the
pose estimate, the particles and the obstacles by the kinds the tree's skills
declare, under the keys the mission mapped them to, never by a key name."""

from __future__ import annotations

import numpy as np
import pytest
from reparto.framework import kinds
from reparto.framework.log import LogReader
from reparto.framework.log.analysis import attempts, counts
from reparto.framework.log.recorder import McapRecorder
from reparto.framework.mission import parse_mission
from reparto.framework.registry import Registry
from reparto.framework.runner import Runner
from reparto.framework.skill import Param, Port, Skill, Status
from reparto.framework.ticks import NodeInfo
from reparto.framework.view.live import LiveFeed, LiveSource
from reparto.framework.view.logsource import LogSource
from reparto.framework.world import Pose2D


class Planner(Skill):
    """A route of three poses ending at x = ``to`` (a stand-in planner)."""

    name = "planner"
    params = {"to": Param(float, doc="x of the end, m", unit="m")}
    writes = {"route": Port(list, "the route", kind="route")}

    def on_tick(self):
        self.bb_set("route", [Pose2D(0.0, 0.0, 0.0), Pose2D(self.p.to / 2, 1.0, 0.0), Pose2D(self.p.to, 2.0, 0.0)])
        return Status.SUCCESS


class Estimator(Skill):
    """A pose estimate, particles and obstacle points, under remappable ports."""

    name = "estimator"
    writes = {
        "pose": Port(Pose2D, "the estimate", kind="pose_estimate"),
        "cloud": Port(np.ndarray, "particles", kind="particles"),
        "seen": Port(None, "obstacle points", kind="recorded_obstacles"),
    }

    def on_tick(self):
        self.bb_set("pose", Pose2D(1.5, -0.5, 0.25))
        self.bb_set("cloud", np.tile([1.5, -0.5, 0.25], (50, 1)))
        self.bb_set("seen", np.array([[3.0, 4.0], [3.1, 4.0]]))
        return Status.SUCCESS


MISSION = """\
mission: kinds
run: {tick_hz: 10}
tree:
  sequence:
    children:
      - estimator: {ports: {pose: where, cloud: belief, seen: blocked}}
      - planner: {to: 4.0, ports: {route: route_there}}
      - wait: {seconds: 0.5}
      - planner: {to: -3.0, ports: {route: route_back}}
      - wait: {seconds: 0.5}
      - planner: {to: 4.0, ports: {route: route_there}}
      - wait: {seconds: 0.5}
"""


@pytest.fixture(scope="module")
def remapped_run(tmp_path_factory):
    """The mission run by the real runner into a log and a live feed."""
    path = tmp_path_factory.mktemp("kinds") / "log.mcap"
    recorder = McapRecorder(path, {"mission_name": "kinds"}, None, threaded=False)
    feed = LiveFeed()
    registry = Registry({"planner": Planner, "estimator": Estimator})
    outcome = Runner(parse_mission(MISSION), registry, None, observers=[recorder, feed]).run()
    assert outcome.status == "SUCCESS"
    return path, feed


def _xs(msg) -> list[float]:
    return [round(p.position.x, 3) for p in msg.poses]


def test_structure_carries_each_nodes_written_kinds(remapped_run):
    path, _ = remapped_run
    with LogReader(path) as log:
        nodes = log.structure_at()
    by_skill = {n.skill: n.kinds for n in nodes if n.skill}
    assert by_skill["estimator"] == {"where": "pose_estimate", "belief": "particles", "blocked": "recorded_obstacles"}
    assert [n.kinds for n in nodes if n.skill == "planner"] == [{"route_there": "route"}, {"route_back": "route"}] + [
        {"route_there": "route"}
    ]


def test_a_remapped_route_is_drawn_and_the_last_written_wins(remapped_run):
    path, _ = remapped_run
    with LogReader(path) as log:
        routes = [_xs(msg) for _t, msg in log.decoded("/route")]
        (_t, est), *_ = list(log.decoded("/robot/pose"))
        (_t, parts), *_ = list(log.decoded("/particles"))
    assert routes == [[0.0, 2.0, 4.0], [0.0, -1.5, -3.0], [0.0, 2.0, 4.0]]
    assert (round(est.pose.position.x, 3), round(est.pose.position.y, 3)) == (1.5, -0.5)
    assert len(parts.poses) == 50 and round(parts.poses[0].position.x, 3) == 1.5


def test_the_viewer_shows_the_remapped_values_from_the_log_and_live(remapped_run):
    path, feed = remapped_run
    source = LogSource(str(path))
    live = LiveSource(feed, "kinds")
    for state in (source.state(source.last_tick), live.state(feed.records[-1].tick)):
        world = state["world"]
        assert [p[0] for p in world["route"]] == [0.0, 2.0, 4.0]
        assert world["est"][:2] == [1.5, -0.5]
        assert world["obstacles"] == [[3.0, 4.0], [3.1, 4.0]]
    for state in (source.state(source.first_tick), live.state(feed.records[0].tick)):  # particles: while recent
        assert state["world"]["particles"] and state["world"]["particles"][0] == [1.5, -0.5]
    back = source.state(source.tick_near(0.7))["world"]  # after the second planner (0.5 s), before the third
    assert [p[0] for p in back["route"]] == [0.0, -1.5, -3.0]


def test_replans_are_a_route_writers_runs_after_its_first(remapped_run):
    path, _ = remapped_run
    with LogReader(path) as log:
        nodes, ticks = log.structure_at(), list(log.ticks())
    assert counts(nodes, attempts(ticks), len(ticks)).replans == 0  # three planner nodes, each ran once
    renamed = [NodeInfo(n.id, n.name, n.kind, n.parent, n.children, n.skill, kinds={}) for n in nodes]
    planner_ids = {n.id for n in nodes if n.skill == "planner"}
    again = [*ticks, *ticks]  # each planner node runs twice: one replan per planner
    assert counts(nodes, attempts(again), len(again)).replans == len(planner_ids)
    assert counts(renamed, attempts(again), len(again)).replans == 0  # no route writer, no planner


def test_kind_keys_follow_the_key_written_last():
    nodes = [
        NodeInfo(0, "a", "plan", None, kinds={"r1": "route"}),
        NodeInfo(1, "b", "plan", None, kinds={"r2": "route", "p": "pose_estimate"}),
    ]
    keys = kinds.KindKeys(nodes)
    bb = {"r1": "one", "r2": "two", "p": "pose"}
    assert keys.keys == {"route": ("r1", "r2"), "pose_estimate": ("p",)}
    assert keys.get(bb, "route") == "one"  # before any write: the first in tree order
    keys.update({"r2": "two"})
    assert keys.get(bb, "route") == "two"
    keys.update({"p": "pose"})
    assert keys.get(bb, "route") == "two" and keys.get(bb, "pose_estimate") == "pose"
    keys.update({"r1": "one"})
    assert keys.key("route") == "r1" and keys.get(bb, "particles", "none") == "none"


def test_an_unknown_kind_is_refused_where_the_port_is_declared():
    with pytest.raises(ValueError, match="unknown port kind 'rout'"):
        Port(list, "a route", kind="rout")
