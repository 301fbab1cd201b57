"""Port remapping: ``ports: {PORT: KEY}`` on a skill node stores the port
under KEY, for the skill, the validator, the log, ``show`` and the schema."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from reparto.framework.cli import main
from reparto.framework.log import LogReader
from reparto.framework.log.recorder import McapRecorder
from reparto.framework.mission import parse_mission
from reparto.framework.registry import installed
from reparto.framework.testing import run_tree
from reparto.framework.validate import check_mission

HERE = Path(__file__).parent
TWO_ROUTES = HERE / "good_missions" / "remapped_ports.yaml"


def final_blackboard(trace) -> dict:
    out: dict = {}
    for tick in trace.ticks:
        out.update(tick.blackboard)
    return out


def test_two_routes_coexist_under_their_own_keys(registry):
    trace = run_tree(TWO_ROUTES, registry=registry, default=None)
    assert trace.result == "SUCCESS"
    bb = final_blackboard(trace)
    assert bb["route_there"] == ["table_A"] and bb["route_back"] == ["table_B"]
    assert "route" not in bb
    assert bb["followed"] == [["table_A"], ["table_B"]]


def test_a_subtree_parameter_names_the_key(registry):
    mission = parse_mission(
        "mission: m\n"
        "tree: {sequence: {children: [{subtree: leg, with: {goal: a, key: r_a}},\n"
        "                             {subtree: leg, with: {goal: b, key: r_b}}]}}\n"
        "subtrees:\n"
        "  leg:\n"
        "    params: [goal, key]\n"
        "    tree: {sequence: {children: [{plan: {goal: '${goal}', ports: {route: '${key}'}}},\n"
        "                                 {follow: {ports: {route: '${key}'}}}]}}\n",
        "<test>",
    )
    trace = run_tree(mission, registry=registry, default=None)
    bb = final_blackboard(trace)
    assert (bb["r_a"], bb["r_b"], bb["followed"]) == (["a"], ["b"], [["a"], ["b"]])


def test_identity_is_the_default(registry):
    trace = run_tree(
        "mission: m\ntree: {sequence: {children: [{plan: {goal: a}}, {follow: {}}]}}\n", registry=registry, default=None
    )
    assert final_blackboard(trace)["route"] == ["a"]
    assert all(n.ports == {} for n in trace.nodes)


def test_mocked_skills_write_through_their_mapping(registry):
    trace = run_tree(TWO_ROUTES, registry=registry, mocks={"plan": [{"status": "SUCCESS", "write": {"route": [1]}}]})
    bb = final_blackboard(trace)
    assert bb["route_there"] == [1] and "route" not in bb


def test_binding_an_undeclared_port_is_refused(registry):
    with pytest.raises(ValueError, match="has no port 'rout'"):
        registry.get("follow")("f", None, {}, ports={"rout": "x"})


def test_shipped_skills_are_checked_for_reads_nothing_writes():
    mission = parse_mission("mission: m\ntree: {follow_path: {ports: {route: route_out}}}\n", "<t>")
    errors = [str(d) for d in check_mission(mission, installed(), check_scene=False)]
    assert any("reads 'route_out' (its port 'route') but nothing in the mission writes it" in e for e in errors)


def test_structure_in_the_log_records_the_mapping(registry, tmp_path):
    trace = run_tree(TWO_ROUTES, registry=registry, default=None)
    plans = [n for n in trace.nodes if n.kind == "plan"]
    assert [n.ports for n in plans] == [{"route": "route_there"}, {"route": "route_back"}]
    assert all("ports" not in n.params for n in trace.nodes)
    rec = McapRecorder(tmp_path / "t.mcap", {"mission": "m"}, threaded=False)
    rec.write_structure(trace.nodes, 0.0)
    rec.close({"status": "SUCCESS"})
    assert LogReader(tmp_path / "t.mcap").structure_at() == trace.nodes


def test_show_prints_the_mapping(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text(
        "mission: m\ntree: {sequence: {children: [{localize_global: {}},\n"
        "  {plan_route: {goal: {x: 1.0, y: 0.0}, ports: {route: route_out}}},\n"
        "  {follow_path: {ports: {route: route_out}}}]}}\n"
    )
    assert main(["show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "plan_route [route -> route_out]" in out and "follow_path [route -> route_out]" in out


def test_schema_knows_each_skills_ports(capsys):
    jsonschema = pytest.importorskip("jsonschema")
    assert main(["schema"]) == 0
    validator = jsonschema.Draft202012Validator(json.loads(capsys.readouterr().out))
    ok = {"mission": "p", "tree": {"follow_path": {"ports": {"route": "route_out"}}}}
    assert not list(validator.iter_errors(ok))
    for bad in ({"follow_path": {"ports": {"rout": "route_out"}}}, {"follow_path": {"ports": {"route": "a b"}}}):
        assert list(validator.iter_errors({"mission": "p", "tree": bad})), bad
