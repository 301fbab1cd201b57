"""The logic of the shipped missions, with every skill scripted."""

from __future__ import annotations

from pathlib import Path

import pytest
from reparto.framework.testing import run_tree
from reparto.framework.validate import load_and_check

MISSIONS = Path(__file__).parents[2] / "missions"


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_mission_is_valid(path):
    assert load_and_check(path).name == path.stem


@pytest.mark.parametrize("name", ["deliver_parcel", "deliver_known_start"])
def test_everything_succeeds_first_time(name):
    trace = run_tree(MISSIONS / f"{name}.yaml")
    assert trace.result == "SUCCESS"
    assert trace.order("localize_global", "align_with_aruco", "pick", "place") == [
        "localize_global",
        "align_with_aruco",
        "pick",
        "place",
    ]
    assert trace.outcomes("plan_route") == ["SUCCESS", "SUCCESS"]


def test_a_failed_grasp_realigns_and_picks_again():
    trace = run_tree(MISSIONS / "deliver_parcel.yaml", {"pick": ["FAILURE", "SUCCESS"]})
    assert trace.result == "SUCCESS"
    assert trace.outcomes("pick") == ["FAILURE", "SUCCESS"]
    assert trace.outcomes("align_with_aruco") == ["SUCCESS", "SUCCESS"]


def test_three_failed_grasps_fail_the_mission_before_driving_on():
    trace = run_tree(MISSIONS / "deliver_parcel.yaml", {"pick": [{"status": "FAILURE", "reason": "grasp_failed"}]})
    assert trace.result == "FAILURE"
    assert trace.outcomes("pick") == ["FAILURE"] * 3
    assert trace.outcomes("plan_route") == ["SUCCESS"]  # only the route to the pickup
    assert trace.ticked("place") == 0
    assert trace.outcome.failure_chain[-1]["name"] == "pick"
    assert trace.outcome.reason == "grasp_failed"


def test_a_blocked_route_is_replanned():
    trace = run_tree(
        MISSIONS / "deliver_parcel.yaml", {"follow_path": [{"status": "FAILURE", "reason": "path_blocked"}, "SUCCESS"]}
    )
    assert trace.result == "SUCCESS"
    assert trace.outcomes("follow_path") == ["FAILURE", "SUCCESS", "SUCCESS"]
    assert trace.outcomes("plan_route") == ["SUCCESS", "SUCCESS", "SUCCESS"]


def test_failed_localization_stops_the_mission_at_once():
    trace = run_tree(MISSIONS / "deliver_parcel.yaml", {"localize_global": ["RUNNING"] * 5 + ["FAILURE"]})
    assert trace.result == "FAILURE"
    assert trace.ticked("localize_global") == 6 and trace.ticked("plan_route") == 0


def test_parameters_reach_the_skills():
    trace = run_tree(MISSIONS / "deliver_parcel.yaml", blackboard={"parcel": 12, "pickup": "table_B"})
    pick = next(n for n in trace.nodes if n.kind == "pick")
    assert pick.params == {"marker_id": "${parcel}"}  # the tree keeps the reference ...
    assert [p["marker_id"] for p in trace.params("pick")] == [12]  # ... the skill gets the value
    assert [p["marker_id"] for p in trace.params("align_with_aruco")] == [12]
    assert [p["target"] for p in trace.params("place")] == ["table_C"]  # the mission's default dropoff
    assert [p["goal"] for p in trace.params("plan_route")] == ["table_B", "table_C"]
    routes = [n.name for n in trace.nodes if n.kind == "subtree" and n.name.startswith("go_to")]
    assert routes == ["go_to goal=${pickup}", "go_to goal=${dropoff}"]


def test_two_parcels_are_delivered_one_after_the_other():
    trace = run_tree(MISSIONS / "deliver_two_parcels.yaml")
    assert trace.result == "SUCCESS"
    assert trace.outcomes("pick") == ["SUCCESS", "SUCCESS"] and trace.outcomes("place") == ["SUCCESS", "SUCCESS"]
    assert trace.order("first_delivery", "second_delivery") == ["first_delivery", "second_delivery"]


def test_a_failed_first_delivery_never_starts_the_second():
    trace = run_tree(MISSIONS / "deliver_two_parcels.yaml", {"place": ["FAILURE"]})
    assert trace.result == "FAILURE"
    assert trace.outcomes("pick") == ["SUCCESS"] and trace.ticked("second_delivery") == 0


def test_kidnapped_robot_relocalizes_before_replanning():
    lost = {"status": "FAILURE", "reason": "lost", "write": {"localized": False}}
    trace = run_tree(
        MISSIONS / "deliver_kidnapped.yaml",
        {
            "follow_path": ["RUNNING", lost, "SUCCESS"],
            "localize_global": [{"status": "SUCCESS", "write": {"localized": True}}],
        },
    )
    assert trace.result == "SUCCESS"
    assert trace.outcomes("localize_global") == ["SUCCESS", "SUCCESS"]  # local at the start, global after lost
    assert trace.outcomes("follow_path") == ["FAILURE", "SUCCESS", "SUCCESS"]


def test_no_route_clears_unmapped_obstacles_and_replans():
    trace = run_tree(
        MISSIONS / "deliver_kidnapped.yaml",
        {
            "plan_route": [{"status": "FAILURE", "reason": "no_path"}, "SUCCESS"],
            "localize_global": [{"status": "SUCCESS", "write": {"localized": True}}],
        },
    )
    assert trace.result == "SUCCESS"
    assert trace.outcomes("clear_obstacles") == ["FAILURE"]  # cleared, then failed on purpose to replan
    writes = [t.blackboard["map_obstacles"] for t in trace.ticks if "map_obstacles" in t.blackboard]
    assert writes == [[]]


DELIVERIES = sorted(p.stem for p in MISSIONS.glob("deliver_*.yaml"))


@pytest.mark.parametrize("name", DELIVERIES + ["navigate_blocked"])
def test_every_delivery_relocalizes_when_lost_and_clears_obstacles_when_no_route(name):
    # issue 10 §5: the blocked-corridor mission could only replan
    lost = {"status": "FAILURE", "reason": "lost", "write": {"localized": False}}
    located = {"status": "SUCCESS", "write": {"localized": True}}
    trace = run_tree(
        MISSIONS / f"{name}.yaml",
        {
            "follow_path": [lost, "SUCCESS"],
            "localize_global": [located],
            "plan_route": ["SUCCESS", {"status": "FAILURE", "reason": "no_path"}, "SUCCESS"],
        },
    )
    assert trace.result == "SUCCESS"
    assert trace.outcomes("localize_global")[:2] == ["SUCCESS", "SUCCESS"]  # the first, then again after lost
    assert trace.outcomes("clear_obstacles")[:1] == ["FAILURE"]  # cleared, then failed on purpose to replan
    assert trace.outcomes("follow_path")[:2] == ["FAILURE", "SUCCESS"]


@pytest.mark.parametrize("reason", ["stalled", "collision"])
@pytest.mark.parametrize("name", DELIVERIES)
def test_a_stall_or_collision_is_replanned(name, reason):
    located = {"status": "SUCCESS", "write": {"localized": True}}
    trace = run_tree(
        MISSIONS / f"{name}.yaml",
        {"follow_path": [{"status": "FAILURE", "reason": reason}, "SUCCESS"], "localize_global": [located]},
    )
    assert trace.result == "SUCCESS"
    assert trace.outcomes("follow_path")[:2] == ["FAILURE", "SUCCESS"]
    assert trace.outcomes("plan_route")[:2] == ["SUCCESS", "SUCCESS"]
