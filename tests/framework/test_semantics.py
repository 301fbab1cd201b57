"""Semantics of every composite, decorator and framework leaf, tick by tick."""

from __future__ import annotations

import pytest
from reparto.framework.skill import Port, Skill, Status
from reparto.framework.testing import run_tree


def mission(tree: str, blackboard: str = "{}") -> str:
    return f"mission: t\nblackboard: {blackboard}\ntree: {tree}\n"


def test_sequence_stops_at_first_failure(registry):
    trace = run_tree(
        mission(
            "{sequence: {children: [{fetch: {marker_id: 1, name: a}}, "
            "{fetch: {marker_id: 2, name: b}}, {fetch: {marker_id: 3, name: c}}]}}"
        ),
        {"fetch": ["SUCCESS", "FAILURE", "SUCCESS"]},
        registry=registry,
    )
    assert trace.result == "FAILURE"
    assert trace.outcomes("a") == ["SUCCESS"] and trace.outcomes("b") == ["FAILURE"]
    assert trace.ticked("c") == 0


def test_sequence_with_memory_does_not_retick_finished_children(registry):
    trace = run_tree(
        mission("{sequence: {children: [{fetch: {marker_id: 1, name: a}}, {wave: {times: 3}}]}}"),
        registry=registry,
        default=None,
    )
    assert trace.result == "SUCCESS"
    assert trace.ticked("a") == 1 and trace.ticked("wave") == 3


def test_reactive_sequence_reticks_earlier_children(registry):
    trace = run_tree(
        mission("{sequence: {memory: false, children: [{fetch: {marker_id: 1, name: a}}, {wave: {times: 3}}]}}"),
        registry=registry,
        default=None,
    )
    assert trace.result == "SUCCESS"
    assert trace.ticked("a") == 3


def test_selector_falls_back_in_order(registry):
    trace = run_tree(
        mission("{selector: {children: [{fail: {name: first}}, {fetch: {marker_id: 1}}, {fail: {name: never}}]}}"),
        registry=registry,
    )
    assert trace.result == "SUCCESS"
    assert trace.order("first", "fetch") == ["first", "fetch"] and trace.ticked("never") == 0


def test_reactive_selector_preempts_running_lower_priority(registry):
    # `check` fails until `waves` reaches 2 (written by the running wave); then it preempts the wave.
    tree = "{selector: {children: [{check: {key: waves, op: '>=', value: 2}}, {wave: {times: 5}}]}}"
    trace = run_tree(mission(tree, "{waves: 0}"), registry=registry, default=None)
    assert trace.result == "SUCCESS"
    assert trace.statuses("wave")[-1] == "INVALID"  # preempted, not finished
    assert trace.ticked("check") == 3


def test_parallel_success_on_all_and_on_one(registry):
    both = "[{wave: {times: 2, name: short}}, {wave: {times: 4, name: long}}]"
    all_ = run_tree(
        mission(f"{{parallel: {{policy: success_on_all, children: {both}}}}}"), registry=registry, default=None
    )
    one = run_tree(
        mission(f"{{parallel: {{policy: success_on_one, children: {both}}}}}"), registry=registry, default=None
    )
    assert all_.result == one.result == "SUCCESS"
    assert len(all_.ticks) == 4 and len(one.ticks) == 2
    assert one.statuses("long")[-1] == "INVALID"


def test_retry_tries_again_up_to_attempts(registry):
    tree = "{retry: {attempts: 3, child: {fetch: {marker_id: 1}}}}"
    ok = run_tree(mission(tree), {"fetch": ["FAILURE", "FAILURE", "SUCCESS"]}, registry=registry)
    assert ok.result == "SUCCESS" and ok.outcomes("fetch") == ["FAILURE", "FAILURE", "SUCCESS"]
    bad = run_tree(mission(tree), {"fetch": ["FAILURE"]}, registry=registry)
    assert bad.result == "FAILURE" and bad.outcomes("fetch") == ["FAILURE"] * 3


def test_repeat_runs_count_times_and_stops_on_failure(registry):
    tree = "{repeat: {count: 3, child: {fetch: {marker_id: 1}}}}"
    ok = run_tree(mission(tree), registry=registry)
    assert ok.result == "SUCCESS" and ok.outcomes("fetch") == ["SUCCESS"] * 3
    bad = run_tree(mission(tree), {"fetch": ["SUCCESS", "FAILURE"]}, registry=registry)
    assert bad.result == "FAILURE" and bad.outcomes("fetch") == ["SUCCESS", "FAILURE"]


def test_timeout_uses_mission_time(registry):
    # 20 Hz ticks: a 10-wave skill needs 10 ticks = 0.45 s after its start.
    short = run_tree(mission("{timeout: {seconds: 0.2, child: {wave: {times: 10}}}}"), registry=registry, default=None)
    assert short.result == "FAILURE" and short.statuses("wave")[-1] == "INVALID"
    assert short.ticks[-1].t_s == pytest.approx(0.2)
    long = run_tree(mission("{timeout: {seconds: 5, child: {wave: {times: 10}}}}"), registry=registry, default=None)
    assert long.result == "SUCCESS"


def test_inverter_force_success_force_failure(registry):
    assert run_tree(mission("{inverter: {child: {fail: {}}}}"), registry=registry).result == "SUCCESS"
    assert run_tree(mission("{inverter: {child: {succeed: {}}}}"), registry=registry).result == "FAILURE"
    assert run_tree(mission("{force_success: {child: {fail: {}}}}"), registry=registry).result == "SUCCESS"
    assert run_tree(mission("{force_failure: {child: {succeed: {}}}}"), registry=registry).result == "FAILURE"


@pytest.mark.parametrize(
    "op, value, expected",
    [
        ("==", 7, "SUCCESS"),
        ("!=", 7, "FAILURE"),
        ("<", 8, "SUCCESS"),
        ("<=", 6, "FAILURE"),
        (">", 6, "SUCCESS"),
        (">=", 8, "FAILURE"),
        ("exists", None, "SUCCESS"),
        ("missing", None, "FAILURE"),
    ],
)
def test_check_compares_blackboard_values(registry, op, value, expected):
    extra = "" if value is None else f", value: {value}"
    trace = run_tree(mission(f"{{check: {{key: parcel, op: '{op}'{extra}}}}}", "{parcel: 7}"), registry=registry)
    assert trace.result == expected


def test_set_then_check_and_references(registry):
    tree = (
        "{sequence: {children: [{set: {key: target, value: '${parcel}'}}, "
        "{check: {key: target, value: 7}}, {fetch: {marker_id: '${target}'}}]}}"
    )
    trace = run_tree(mission(tree, "{parcel: 7}"), registry=registry, default=None)
    assert trace.result == "SUCCESS"
    writes = {k: v for t in trace.ticks for k, v in t.blackboard.items()}
    assert writes["target"] == 7 and writes["carrying"] == 7


def test_wait_counts_mission_time(registry):
    trace = run_tree(
        mission("{sequence: {children: [{wait: {seconds: 1.0}}, {succeed: {name: after}}]}}"), registry=registry
    )
    assert trace.result == "SUCCESS"
    assert trace.ticks[-1].t_s == pytest.approx(1.0)


def test_subtree_arguments_become_parameters(registry):
    text = """
mission: t
blackboard: {parcel: 12}
tree:
  sequence:
    children:
      - subtree: grab
        with: {what: "${parcel}"}
      - wait: {seconds: 0.05}
      - subtree: grab
        with: {what: 3}
subtrees:
  grab:
    params: [what]
    tree: {fetch: {marker_id: "${what}"}}
"""
    trace = run_tree(text, registry=registry, default=None)
    carried = [t.blackboard["carrying"] for t in trace.ticks if "carrying" in t.blackboard]
    assert carried == [12, 3]
    assert {n.name for n in trace.nodes if n.kind == "subtree"} == {"grab what=${parcel}", "grab what=3"}


def test_skill_exception_fails_its_node_and_the_mission_ends_cleanly(registry):
    trace = run_tree(
        mission("{selector: {children: [{explode: {}}, {succeed: {name: recovered}}]}}"),
        registry=registry,
        default=None,
    )
    assert trace.result == "SUCCESS"
    tick = trace.ticks[0]
    explode = next(nt for nt in tick.nodes if nt.id in trace.ids("explode"))
    assert explode.status == "FAILURE" and "RuntimeError: boom" in explode.feedback
    assert any(m.level == "ERROR" and "boom" in m.text for m in tick.messages)


def test_failure_chain_reaches_the_failing_leaf(registry):
    trace = run_tree(
        mission(
            "{sequence: {name: deliver, children: [{retry: {name: fetch_retry, attempts: 2, "
            "child: {fetch: {marker_id: 1}}}}]}}"
        ),
        {"fetch": [{"status": "FAILURE", "reason": "grasp_failed"}]},
        registry=registry,
    )
    assert trace.result == "FAILURE"
    chain = trace.outcome.failure_chain
    assert [c["name"] for c in chain] == ["deliver", "fetch_retry", "fetch"]
    assert chain[-1]["reason"] == "grasp_failed" and trace.outcome.reason == "grasp_failed"


class Roll(Skill):
    """Writes a draw of its random generator each tick, three ticks long."""

    name = "roll"
    writes = {"roll": Port(float, "the last draw")}

    def on_start(self):
        self.n = 0

    def on_tick(self):
        self.n += 1
        self.bb_set("roll", float(self.rng.random()))
        return Status.SUCCESS if self.n >= 3 else Status.RUNNING


def test_same_seed_same_trace_another_seed_another(registry):
    """Each node's generator is seeded from the mission seed and the node:
    a run repeats exactly from its seed, and only from it."""
    tree = "{sequence: {children: [{roll: {name: r1}}, {wave: {times: 2}}, {roll: {name: r2}}]}}"

    def rolls(seed):
        trace = run_tree(mission(tree), registry=registry, extra_skills=[Roll], default=None, seed=seed)
        return trace, [t.blackboard["roll"] for t in trace.ticks if "roll" in t.blackboard]

    (a, rolls_a), (b, rolls_b), (_, rolls_c) = rolls(5), rolls(5), rolls(6)
    assert len(rolls_a) == 6 and len(set(rolls_a)) == 6  # two nodes, three draws each, all different
    assert a.ticks == b.ticks and rolls_a == rolls_b
    assert rolls_c != rolls_a and not set(rolls_c) & set(rolls_a)


def test_a_selector_whose_children_all_fail_reports_the_last_one(registry):
    """As py_trees' Selector does: its final outcome is the last child's,
    so the failure chain (and the mission's reason) follows the last."""
    trace = run_tree(
        mission(
            "{selector: {name: sel, children: [{fetch: {name: a, marker_id: 1}}, {fetch: {name: b, marker_id: 2}}]}}"
        ),
        {"fetch": [{"status": "FAILURE", "reason": "unreachable"}, {"status": "FAILURE", "reason": "grasp_failed"}]},
        registry=registry,
    )
    assert trace.result == "FAILURE" and trace.outcomes("a") == ["FAILURE"] and trace.outcomes("b") == ["FAILURE"]
    chain = trace.outcome.failure_chain
    assert [c["name"] for c in chain] == ["sel", "b"]
    assert chain[-1]["reason"] == "grasp_failed" and trace.outcome.reason == "grasp_failed"


def test_defaults_fill_parameters_the_mission_leaves_out(registry):
    trace = run_tree(
        mission("{sequence: {children: [{wave: {}}, {check: {key: waves, value: 2}}]}}"),
        registry=registry,
        default=None,
    )
    assert trace.result == "SUCCESS" and trace.ticked("wave") == 2  # times defaults to 2


def test_run_time_values_are_checked_when_the_node_starts(registry):
    # `set` writes 50 at run time; the validator cannot know it, the skill's start can.
    tree = "{sequence: {children: [{set: {key: n, value: 50}}, {wave: {times: '${n}'}}]}}"
    trace = run_tree(mission(tree), registry=registry, default=None)
    assert trace.result == "FAILURE"
    chain = trace.outcome.failure_chain
    assert chain[-1]["reason"] == "bad_parameter" and "must be <= 10, got 50" in chain[-1]["feedback"]
