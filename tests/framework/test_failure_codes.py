"""Failure codes: declared by each skill, written to its failure port,
checked by the validator, listed in docs/skills.md."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from reparto.framework.commands.skills import failure_table
from reparto.framework.errors import InputError
from reparto.framework.mission import parse_mission
from reparto.framework.registry import installed
from reparto.framework.skill import FAILURE_PORT, FRAMEWORK_FAILURES, Param, Port, Skill, Status
from reparto.framework.testing import mock_skill, run_tree, undeclared_failures
from reparto.framework.validate import check_mission

ROOT = Path(__file__).parents[2]
MISSIONS = ROOT / "missions"
CODE = re.compile(r"[a-z][a-z0-9_]*")


@pytest.mark.parametrize("name", installed().names())
def test_every_built_in_skill_declares_the_codes_it_fails_with(name):
    cls = installed().get(name)
    assert cls.failures, f"{name} declares no failure codes"
    assert all(CODE.fullmatch(c) and doc for c, doc in cls.failures.items())
    assert undeclared_failures(cls) == []
    assert FAILURE_PORT in cls.writes


class Dock(Skill):
    """Fails with the code its parameter names (a declared one or not)."""

    name = "dock"
    failures = {"no_dock": "no dock in sight"}
    writes = {"docked": Port(bool, "true once docked")}
    params = {"code": Param(str, default="", doc="the code to fail with; 'bare': FAILURE without one; empty: succeed")}

    def on_tick(self):
        if self.p.code == "bare":
            return Status.FAILURE
        return self.fail(self.p.code, "as told") if self.p.code else Status.SUCCESS


class Sloppy(Skill):
    """A skill whose code has a failure it does not declare."""

    name = "sloppy"
    failures = {"ok_code": "declared"}

    def on_tick(self):
        if self.world is None:
            return self.fail("ok_code")
        return self.fail("forgotten_code", "never declared")


def test_the_static_scan_finds_an_undeclared_literal_code_in_an_untested_branch():
    assert undeclared_failures(Sloppy) == ["forgotten_code"]
    assert undeclared_failures(Dock) == []  # its code is a parameter: the runtime check's business


def run(tree: str, **kw):
    return run_tree(parse_mission(f"mission: m\ntree: {tree}\n", "<test>"), default=None, extra_skills=[Dock], **kw)


def writes_of(trace, key):
    return [t.blackboard[key] for t in trace.ticks if key in t.blackboard]


def test_the_failure_port_holds_the_code_after_failure_and_none_after_success():
    trace = run("{sequence: {children: [{dock: {}}, {wait: {seconds: 0.05}}, {dock: {code: no_dock}}]}}")
    assert trace.result == "FAILURE"
    assert writes_of(trace, FAILURE_PORT) == [None, "no_dock"]
    assert trace.outcome.failure_chain[-1]["reason"] == "no_dock" and trace.outcome.reason == "no_dock: as told"


def test_ports_store_the_failure_code_elsewhere():
    trace = run("{dock: {code: no_dock, ports: {failure_reason: dock_error}}}")
    assert writes_of(trace, "dock_error") == ["no_dock"] and writes_of(trace, FAILURE_PORT) == []


def test_an_undeclared_code_fails_the_node_as_a_bug_and_says_which():
    trace = run("{dock: {code: docked_badly}}")
    chain = trace.outcome.failure_chain
    assert chain[-1]["reason"] == "exception"
    assert "UndeclaredFailure" in chain[-1]["feedback"] and "'docked_badly'" in chain[-1]["feedback"]
    assert "no_dock" in chain[-1]["feedback"]  # what it declares
    assert writes_of(trace, FAILURE_PORT) == ["exception"]
    assert any(m.level == "ERROR" and "docked_badly" in m.text for t in trace.ticks for m in t.messages)


def test_failure_without_a_code_is_unspecified():
    trace = run("{dock: {code: bare}}")
    assert trace.outcome.failure_chain[-1]["reason"] == "unspecified" == writes_of(trace, FAILURE_PORT)[-1]
    assert "unspecified" in FRAMEWORK_FAILURES


def test_a_mock_may_only_fail_with_a_declared_code():
    real = installed().get("plan_route")
    assert mock_skill(real, [{"status": "FAILURE", "reason": "no_path"}]).failures == real.failures
    with pytest.raises(ValueError, match="mock of 'plan_route' fails with 'no_route'"):
        mock_skill(real, [{"status": "FAILURE", "reason": "no_route"}])


def test_a_selector_branches_on_the_failure_code():
    tree = (
        "{selector: {children: [{dock: {code: no_dock, ports: {failure_reason: why}}},"
        " {sequence: {name: on_no_dock, children: [{check: {key: why, value: no_dock}}, {succeed: {}}]}},"
        " {sequence: {name: on_other, children: [{check: {key: why, op: '!=', value: no_dock}}, {fail: {}}]}}]}}"
    )
    trace = run(tree)
    assert trace.result == "SUCCESS" and trace.outcomes("on_no_dock") == ["SUCCESS"] and not trace.ticked("on_other")


def errors(text: str) -> list[str]:
    reg = installed().copy()
    reg.register(Dock)
    return [str(d) for d in check_mission(parse_mission(text, "<m>"), reg, check_scene=False)]


def test_validation_accepts_declared_codes_references_and_keys_others_write():
    assert (
        errors(
            "mission: m\ntree: {selector: {children: [{dock: {}}, {check: {key: failure_reason, value: no_dock}}]}}\n"
        )
        == []
    )
    assert (
        errors(  # a framework code, and != and in
            "mission: m\ntree: {selector: {children: [{dock: {}},"
            " {check: {key: failure_reason, op: '!=', value: exception}},"
            " {check: {key: failure_reason, op: in, value: [no_dock, bad_parameter]}}]}}\n"
        )
        == []
    )
    assert (
        errors(  # known only at run time
            "mission: m\nblackboard: {want: no_dock}\n"
            "tree: {selector: {children: [{dock: {}}, {check: {key: failure_reason, value: '${want}'}}]}}\n"
        )
        == []
    )
    assert (
        errors(  # a set node writes the key too: any value may be compared
            "mission: m\ntree: {selector: {children: [{dock: {}}, {set: {key: failure_reason, value: mine}},"
            " {check: {key: failure_reason, value: mine}}]}}\n"
        )
        == []
    )


def test_validation_rejects_a_code_no_writer_of_the_key_declares():
    [line] = errors(
        "mission: m\ntree: {selector: {children: [{dock: {ports: {failure_reason: why}}},\n"
        "  {check: {key: why, value: no_dok}}]}}\n"
    )
    assert (
        line == "<m>:3:29: error: check: 'no_dok' is not a failure code of any writer of 'why' (dock)"
        " (did you mean 'no_dock'?)"
    )
    [line] = errors(  # the default 'true' is no code either
        "mission: m\ntree: {selector: {children: [{dock: {}}, {check: {key: failure_reason}}]}}\n"
    )
    assert "True is not a failure code of any writer of 'failure_reason' (dock)" in line


def test_the_schema_and_skills_summary_know_the_codes():
    from reparto.framework.schema import mission_schema, skill_summary

    summary = skill_summary(installed().get("follow_path"))
    assert {"path_blocked", "lost", "collision", "stalled", "exception"} <= set(summary["failures"])
    text = str(mission_schema(installed()))
    assert "failure code after FAILURE" in text and "path_blocked" in text


def test_docs_skills_md_holds_the_generated_table_of_codes():
    doc = (ROOT / "docs" / "skills.md").read_text()
    assert failure_table(installed()) in doc, "regenerate it: reparto skills --failures"


@pytest.mark.parametrize(
    ("reason", "cleared"), [("no_path", True), ("start_in_obstacle", True), ("no_estimate", False)]
)
def test_the_shared_recovery_clears_obstacles_only_when_that_can_help(reason, cleared):
    trace = run_tree(
        MISSIONS / "navigate_blocked.yaml",
        {"plan_route": [{"status": "FAILURE", "reason": reason}, "SUCCESS"]},
    )
    assert trace.result == "SUCCESS"  # the retry plans again either way
    assert writes_of(trace, "plan_failure")[:2] == [reason, None]
    assert writes_of(trace, "map_obstacles") == ([[]] if cleared else [])
    assert trace.outcomes("clearing_helps") == ["SUCCESS" if cleared else "FAILURE"]


def test_a_bad_code_in_a_shipped_style_mission_is_an_error_at_its_line(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(
        "mission: m\ninclude: [" + str(MISSIONS / "shared" / "navigation.yaml") + "]\nscene: office\n"
        "tree:\n  selector:\n    children:\n      - subtree: go_to\n        with: {goal: home}\n"
        "      - check: {key: failure_reason, value: blokced}\n"
    )
    from reparto.framework.validate import load_and_check

    with pytest.raises(InputError) as info:
        load_and_check(path, check_scene=False)
    assert any(":9:" in str(d) and "'blokced'" in str(d) for d in info.value.diagnostics), info.value


def test_the_log_and_its_report_name_the_code(tmp_path):
    from reparto.framework.log import LogReader, McapRecorder
    from reparto.framework.log.report import analyse, report_json
    from reparto.framework.runner import Runner

    reg = installed().copy()
    reg.register(Dock)
    mission = parse_mission("mission: m\ntree: {retry: {attempts: 2, child: {dock: {code: no_dock}}}}\n", "<m>")
    path = tmp_path / "log.mcap"
    outcome = Runner(mission, reg, None, observers=[McapRecorder(path, {}, threaded=False)]).run()
    assert outcome.status == "FAILURE" and outcome.failure_chain[-1]["reason"] == "no_dock"
    with LogReader(path) as log:
        written = [t.blackboard[FAILURE_PORT] for t in log.ticks() if FAILURE_PORT in t.blackboard]
        report = report_json(analyse(log))
    assert written and set(written) == {"no_dock"}  # (a write of the same object is logged once)
    assert report["chain"][-1]["feedback"].startswith("no_dock: ") and report["status"] == "FAILURE"


def test_plan_route_declares_every_reason_its_planner_returns():
    """plan_route fails with its planner's reason (a code the static scan
    cannot see): every reason a PlanResult is built with is declared."""
    import ast

    source = (ROOT / "skills" / "lib" / "grid_planner.py").read_text()
    reasons = {
        call.args[3].value
        for call in ast.walk(ast.parse(source))
        if isinstance(call, ast.Call)
        and getattr(call.func, "id", None) == "PlanResult"
        and len(call.args) > 3
        and isinstance(call.args[3], ast.Constant)
    }
    assert reasons and reasons <= set(installed()["plan_route"].failures), reasons
