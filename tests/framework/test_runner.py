"""The runner: time limit, interruption, records, a fake world stepping."""

from __future__ import annotations

from reparto.framework.mission import parse_mission
from reparto.framework.runner import Runner


class CountingBackend:
    """A WorldBackend stand-in that records how the runner drives it."""

    world = None
    truth = None

    def __init__(self):
        self.steps, self.closed = [], False

    def step(self, dt_s):
        self.steps.append(dt_s)

    def close(self):
        self.closed = True


class ListRecorder:
    def __init__(self):
        self.structure, self.ticks, self.outcome = None, [], None

    def write_structure(self, nodes, t_s):
        self.structure = list(nodes)

    def write_tick(self, record, telemetry, blackboard):
        self.ticks.append((record, dict(blackboard.items())))

    def close(self, outcome):
        self.outcome = outcome


def test_time_limit_ends_a_running_mission(registry):
    mission = parse_mission("mission: t\nrun: {tick_hz: 10, time_limit_s: 1.0}\ntree: {wait: {seconds: 60}}\n")
    backend, recorder = CountingBackend(), ListRecorder()
    outcome = Runner(mission, registry, backend, recorder=recorder).run()
    assert outcome.status == "TIMEOUT" and outcome.exit_code == 1
    assert len(recorder.ticks) == 11 and recorder.ticks[-1][0].t_s == 1.0
    assert backend.steps == [0.1] * 10 and backend.closed
    assert recorder.outcome["status"] == "TIMEOUT"


def test_request_stop_stops_running_skills_and_closes_everything(registry):
    mission = parse_mission("mission: t\ntree: {wave: {times: 10}}\n")
    backend, recorder = CountingBackend(), ListRecorder()
    runner = Runner(mission, registry, backend, recorder=recorder)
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
    outcome = Runner(mission, registry, None, recorder=recorder).run()
    assert outcome.status == "SUCCESS" and outcome.ticks == 2
    assert [n.kind for n in recorder.structure] == ["wave"]
    first, second = recorder.ticks
    assert first[0].blackboard == {"times": 2, "waves": 1} and second[0].blackboard == {"waves": 2}
    assert second[1]["waves"] == 2 and second[0].root_status == "SUCCESS"
