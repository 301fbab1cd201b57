"""The runner: time limit, interruption, records, observers, a fake world stepping."""

from __future__ import annotations

import io
import re

import pytest
from reparto.framework.mission import parse_mission
from reparto.framework.observer import TickObserver
from reparto.framework.progress import RichProgress, running_leaf
from reparto.framework.runner import Runner
from reparto.framework.ticks import NodeTick, TickRecord


class CountingBackend:
    """A WorldBackend stand-in that records how the runner drives it."""

    world = None
    truth = None

    def __init__(self):
        self.steps, self.closed, self.telemetry_calls = [], False, 0

    def telemetry(self):
        self.telemetry_calls += 1
        return f"telemetry {self.telemetry_calls}"

    def step(self, dt_s):
        self.steps.append(dt_s)

    def close(self):
        self.closed = True


class ListRecorder(TickObserver):
    """Keeps every call; ``fail_at`` names a call that raises (``on_tick``
    at tick ``fail_tick``)."""

    def __init__(self, fail_at: str | None = None, fail_tick: int = 0, name: str = ""):
        self.structure, self.ticks, self.outcome, self.telemetry = None, [], None, []
        self.fail_at, self.fail_tick, self.name, self.closes = fail_at, fail_tick, name, 0

    def on_structure(self, nodes, t_s):
        if self.fail_at == "on_structure":
            raise OSError("disk full")
        self.structure = list(nodes)

    def on_tick(self, record, telemetry, blackboard):
        if self.fail_at == "on_tick" and record.tick == self.fail_tick:
            raise OSError("disk full")
        self.ticks.append((record, dict(blackboard.items())))
        self.telemetry.append(telemetry)

    def on_close(self, outcome):
        self.closes += 1
        self.outcome = outcome.as_dict()
        if self.fail_at == "on_close":
            raise OSError("disk full")


def test_time_limit_ends_a_running_mission(registry):
    mission = parse_mission("mission: t\nrun: {tick_hz: 10, time_limit_s: 1.0}\ntree: {wait: {seconds: 60}}\n")
    backend, recorder = CountingBackend(), ListRecorder()
    outcome = Runner(mission, registry, backend, observers=[recorder]).run()
    assert outcome.status == "TIMEOUT" and outcome.exit_code == 1
    assert len(recorder.ticks) == 11 and recorder.ticks[-1][0].t_s == 1.0
    assert backend.steps == [0.1] * 10 and backend.closed
    assert recorder.outcome["status"] == "TIMEOUT"


def test_request_stop_stops_running_skills_and_closes_everything(registry):
    mission = parse_mission("mission: t\ntree: {wave: {times: 10}}\n")
    backend, recorder = CountingBackend(), ListRecorder()
    runner = Runner(mission, registry, backend, observers=[recorder])
    original = backend.step

    def step(dt):
        original(dt)
        if len(backend.steps) == 3:
            runner.request_stop("test")

    backend.step = step
    outcome = runner.run()
    assert outcome.status == "INTERRUPTED" and outcome.reason == "test"
    assert runner.tree.root.status.value == "INVALID"  # terminated, not left running
    assert backend.closed and recorder.outcome["status"] == "INTERRUPTED"


def test_records_carry_structure_writes_and_the_blackboard(registry):
    mission = parse_mission("mission: t\nblackboard: {times: 2}\ntree: {wave: {times: '${times}'}}\n")
    recorder = ListRecorder()
    outcome = Runner(mission, registry, None, observers=[recorder]).run()
    assert outcome.status == "SUCCESS" and outcome.ticks == 2
    assert [n.kind for n in recorder.structure] == ["wave"]
    first, second = recorder.ticks
    assert first[0].blackboard == {"times": 2, "waves": 1}
    assert second[0].blackboard == {"waves": 2, "failure_reason": None}  # the failure port: None on SUCCESS
    assert second[1]["waves"] == 2 and second[0].root_status == "SUCCESS"


def test_observers_see_every_tick_in_order_with_telemetry_when_one_needs_it(registry):
    mission = parse_mission("mission: t\ntree: {wave: {times: 3}}\n")
    calls = []

    class Named(ListRecorder):
        def on_tick(self, record, telemetry, blackboard):
            calls.append((self.name, record.tick))
            super().on_tick(record, telemetry, blackboard)

    class Blind(Named):
        needs_telemetry = False

    first, second = Named(name="first"), Blind(name="second")
    backend = CountingBackend()
    Runner(mission, registry, backend, observers=[first, second]).run()
    assert calls == [("first", 0), ("second", 0), ("first", 1), ("second", 1), ("first", 2), ("second", 2)]
    assert first.telemetry == ["telemetry 1", "telemetry 2", "telemetry 3"] == second.telemetry

    blind, backend = Blind(name="alone"), CountingBackend()
    Runner(mission, registry, backend, observers=[blind]).run()
    assert blind.telemetry == [None] * 3 and backend.telemetry_calls == 0


def test_an_observer_failing_on_a_tick_ends_the_run_as_error_and_everything_is_closed(registry):
    mission = parse_mission("mission: t\ntree: {wave: {times: 10}}\n")
    backend, good, bad = CountingBackend(), ListRecorder(), ListRecorder("on_tick", fail_tick=2, name="log")
    runner = Runner(mission, registry, backend, observers=[bad, good])
    outcome = runner.run()
    assert outcome.status == "ERROR" and outcome.exit_code == 3
    assert outcome.reason == "log.on_tick failed: OSError: disk full"
    assert outcome.ticks == 3 and len(backend.steps) == 2  # stopped at the failing tick
    assert runner.tree.root.status.value == "INVALID"  # running skills were stopped
    assert backend.closed and bad.closes == good.closes == 1
    assert bad.outcome["status"] == good.outcome["status"] == "ERROR"
    assert good.outcome["reason"] == outcome.reason


def test_an_observer_failing_at_structure_ends_the_run_before_the_first_tick(registry):
    mission = parse_mission("mission: t\ntree: {wave: {times: 3}}\n")
    backend, bad = CountingBackend(), ListRecorder("on_structure")
    outcome = Runner(mission, registry, backend, observers=[bad]).run()
    assert (outcome.status, outcome.ticks) == ("ERROR", 0) and bad.ticks == [] and backend.steps == []
    assert "ListRecorder.on_structure failed: OSError" in outcome.reason and bad.outcome["status"] == "ERROR"


@pytest.mark.parametrize(
    "mission_text, before",
    [
        ("mission: t\ntree: {wave: {times: 2}}\n", "SUCCESS"),
        ("mission: t\ntree: {explode: {}}\n", "FAILURE"),
    ],
)
def test_an_observer_failing_to_close_turns_the_outcome_into_error(registry, mission_text, before):
    bad, later = ListRecorder("on_close", name="log"), ListRecorder()
    outcome = Runner(parse_mission(mission_text), registry, None, observers=[bad, later]).run()
    assert bad.outcome["status"] == later.outcome["status"] == before  # what they were told
    assert outcome.status == "ERROR" and outcome.reason == "log.on_close failed: OSError: disk full"
    assert outcome.failure_chain == [] and later.closes == 1


def test_progress_line_fits_the_terminal_and_the_final_one_stays(registry):
    pytest.importorskip("rich")
    from rich.console import Console

    mission = parse_mission(
        "mission: t\ntree: {sequence: {children: [{wave: {times: 2}}, "
        "{wave: {name: second_with_a_very_long_name_that_does_not_fit_in_forty_columns, "
        "times: 3}}]}}\n"
    )
    stream = io.StringIO()
    progress = RichProgress(Console(file=stream, width=40, force_terminal=True, color_system=None))
    progress.min_period_s = 0.0  # every tick drawn
    seen = []

    class Snapshot(TickObserver):
        def on_tick(self, record, telemetry, blackboard):
            seen.append(stream.getvalue())

    outcome = Runner(mission, registry, None, observers=[progress, Snapshot()]).run()
    lines = [re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", line) for line in stream.getvalue().replace("\r", "\n").split("\n")]
    drawn = [line for line in lines if line.strip()]
    assert drawn and max(len(line) for line in drawn) <= 40  # cut to the width, never wrapped
    assert any("wave:" in line for line in drawn) and any("second_with" in line and "\u2026" in line for line in drawn)
    assert drawn[-1].startswith("t=") and drawn[-1].rstrip().endswith(outcome.status)  # the final line stays
    assert len(seen) == outcome.ticks


def test_running_leaf_is_the_first_running_node_to_finish_its_tick():
    record = TickRecord(
        3,
        0.15,
        "RUNNING",
        (NodeTick(4, "SUCCESS"), NodeTick(5, "RUNNING", "driving"), NodeTick(2, "RUNNING"), NodeTick(0, "RUNNING")),
    )
    assert running_leaf(record) == (5, "driving")
    assert running_leaf(TickRecord(0, 0.0, "SUCCESS", (NodeTick(0, "SUCCESS"),))) == (None, "")
