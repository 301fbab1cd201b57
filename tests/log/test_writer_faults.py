"""A log that cannot be written stops the mission as ERROR (never a false
success) and keeps what was written readable; values the log cannot encode
or pickle are kept as their repr with a warning and never stop the mission."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading

from reparto.framework.log import LogReader, ProcessRecorder
from reparto.framework.mission import parse_mission
from reparto.framework.registry import Registry
from reparto.framework.runner import Runner
from reparto.framework.skill import Port, Skill, Status


class HoldLock(Skill):
    """Writes a value nothing can pickle (a lock) and a custom object, then waits."""

    name = "hold_lock"
    writes = {"lock": Port(None, "a lock"), "thing": Port(None, "a custom object")}

    def on_start(self):
        self.n = 0

    def on_tick(self):
        self.n += 1
        if self.n == 1:
            self.bb_set("lock", threading.Lock())
            self.bb_set("thing", _Thing())
        return Status.SUCCESS if self.n >= 30 else Status.RUNNING


class Planner(Skill):
    """Declares a route port and waits (the mission's blackboard holds a bad route)."""

    name = "planner"
    writes = {"route": Port(list, "a route", kind="route")}

    def on_tick(self):
        return Status.RUNNING


class _Thing:
    def __repr__(self) -> str:
        return "<a thing>"


def _run(tmp_path, text, registry=None, **options):
    path = tmp_path / "log.mcap"
    recorder = ProcessRecorder(path, {"mission_name": "t"}, None, **options)
    outcome = Runner(parse_mission(text), registry or Registry({}), None, observers=[recorder]).run()
    return outcome, path


def test_unpicklable_blackboard_values_are_logged_as_repr_with_a_warning(tmp_path, capfd):
    outcome, path = _run(tmp_path, "mission: t\ntree: {hold_lock: {}}\n", Registry({"hold_lock": HoldLock}))
    assert outcome.status == "SUCCESS" and outcome.ticks == 30
    with LogReader(path) as log:
        assert log.indexed and log.outcome["status"] == "SUCCESS"
        ticks = list(log.ticks())
        assert len(ticks) == 30
        lock = ticks[0].blackboard["lock"]
        assert lock["__type__"] == "repr" and "lock" in lock["repr"]
        assert ticks[0].blackboard["thing"]["repr"] == "<a thing>"
        warnings = [m.text for t in ticks for m in t.messages if m.level == "WARNING"]
        assert len(warnings) == 1 and "'lock'" in warnings[0] and "repr" in warnings[0]
        assert log.blackboard_at(1.0)["lock"]["__type__"] == "repr"
    assert "warning: blackboard 'lock'" in capfd.readouterr().err


def test_a_wrong_typed_route_is_logged_and_warned_not_fatal(tmp_path, capfd):
    text = (
        "mission: t\nblackboard: {route_out: 5}\nrun: {tick_hz: 10}\n"
        "tree: {parallel: {policy: success_on_one, children: [{wait: {seconds: 2}}, "
        "{planner: {ports: {route: route_out}}}]}}\n"
    )
    outcome, path = _run(tmp_path, text, Registry({"planner": Planner}))
    assert outcome.status == "SUCCESS" and outcome.ticks == 21
    with LogReader(path) as log:
        assert log.outcome["status"] == "SUCCESS"
        ticks = list(log.ticks())
        assert len(ticks) == 21 and ticks[0].blackboard["route_out"] == 5
        assert any("'route_out'" in m.text and m.level == "WARNING" for m in ticks[0].messages)
    assert "is not a route" in capfd.readouterr().err


FULL_DISK = textwrap.dedent("""
    import resource, signal, sys
    from reparto.framework.log import ProcessRecorder
    from reparto.framework.mission import parse_mission
    from reparto.framework.registry import Registry
    from reparto.framework.runner import Runner
    if __name__ == "__main__":
        path, limit = sys.argv[1], int(sys.argv[2])
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the child inherits both: writes fail with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        text = "mission: t\\nblackboard: {note: %r}\\nrun: {tick_hz: 50}\\ntree: {wait: {seconds: 600}}\\n"
        mission = parse_mission(text % ("x" * 1900))
        rec = ProcessRecorder(path, {"mission_name": "t"}, None, chunk_size=8192, snapshot_period_s=0.02)
        outcome = Runner(mission, Registry({}), None, observers=[rec]).run()
        print(outcome.status, outcome.exit_code, outcome.ticks)
        print(outcome.reason)
""")


def test_a_full_disk_stops_the_mission_with_the_cause_and_keeps_the_log_readable(tmp_path):
    script, path = tmp_path / "full.py", tmp_path / "log.mcap"
    script.write_text(FULL_DISK)
    proc = subprocess.run(
        [sys.executable, str(script), str(path), str(200_000)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    status, reason = proc.stdout.strip().splitlines()
    assert status.split()[:2] == ["ERROR", "3"]
    assert int(status.split()[2]) < 30_000  # stopped, not run to its end
    assert reason == f"log: file too large writing {path}"
    assert "Traceback" not in proc.stderr
    with LogReader(path) as log:
        assert not log.indexed and log.warnings
        ticks = list(log.ticks())
        assert len(ticks) > 100
        assert [t.tick for t in ticks] == list(range(len(ticks)))


def test_a_log_that_cannot_be_opened_is_one_line_before_the_mission(tmp_path):
    from reparto.framework.errors import LogWriteError

    target = tmp_path / "a_directory"
    target.mkdir()
    try:
        ProcessRecorder(target, {}, None)
    except LogWriteError as exc:
        assert str(exc) == f"log: is a directory writing {target}"
    else:
        raise AssertionError("no error")


class _BadRepr:
    def __repr__(self) -> str:
        raise RuntimeError("no repr")


def test_values_without_equality_or_repr_never_stop_the_in_process_recorder(tmp_path):
    import numpy as np
    from reparto.framework.log import McapRecorder
    from reparto.framework.ticks import NodeInfo, NodeTick, TickRecord

    path = tmp_path / "odd.mcap"
    with McapRecorder(path, {}) as rec:
        rec.write_structure([NodeInfo(0, "a", "sequence", None)], 0.0)
        for i in range(3):
            bb = {"route": [np.array([1.0, 2.0]), np.array([3.0, 4.0])], "bad": _BadRepr(), "keys": {(1, 2): "t"}}
            rec.write_tick(TickRecord(i, i * 0.05, "RUNNING", (NodeTick(0, "RUNNING", ""),), bb), None, bb)
    with LogReader(path) as log:
        ticks = list(log.ticks())
    assert len(ticks) == 3
    assert ticks[0].blackboard["bad"]["repr"].startswith("<_BadRepr object: repr failed")
    assert ticks[0].blackboard["keys"] == {"(1, 2)": "t"}


def test_lone_surrogates_in_names_and_messages_are_logged_escaped(tmp_path):
    from reparto.framework.log import McapRecorder
    from reparto.framework.ticks import LogMessage, NodeInfo, NodeTick, TickRecord

    path = tmp_path / "surrogates.mcap"
    odd = "a\ud800b"
    with McapRecorder(path, {"mission_name": odd}) as rec:
        rec.write_structure([NodeInfo(0, odd, "sequence", None)], 0.0)
        rec.write_tick(
            TickRecord(0, 0.0, "SUCCESS", (NodeTick(0, "SUCCESS", odd),), {odd: odd}, (LogMessage("INFO", odd, odd),)),
            None,
            {odd: odd},
        )
        rec.close({"status": "SUCCESS", "reason": odd})
    with LogReader(path) as log:
        (tick,) = list(log.ticks())
        assert log.structure_at()[0].name == odd and tick.nodes[0].feedback == odd  # JSON escapes read back
        assert tick.messages[0].text == "a\\ud800b" and log.outcome["reason"] == "a\\ud800b"


def test_a_writer_process_that_dies_mid_run_is_an_error_naming_it(tmp_path):
    import os
    import signal as sig

    class KillWriter(Skill):
        """On its 5th tick kills the log writer process (an OOM killer would)."""

        name = "kill_writer"
        recorder = None

        def on_start(self):
            self.n = 0

        def on_tick(self):
            self.n += 1
            if self.n == 5:
                os.kill(KillWriter.recorder._proc.pid, sig.SIGKILL)
                KillWriter.recorder._proc.join(10)
            return Status.SUCCESS if self.n >= 200 else Status.RUNNING

    path = tmp_path / "log.mcap"
    KillWriter.recorder = rec = ProcessRecorder(path, {"mission_name": "t"}, None)
    outcome = Runner(
        parse_mission("mission: t\ntree: {kill_writer: {}}\n"),
        Registry({"kill_writer": KillWriter}),
        None,
        observers=[rec],
    ).run()
    assert outcome.status == "ERROR" and outcome.exit_code == 3 and outcome.ticks < 200
    assert outcome.reason == f"log: the log writer process was killed by SIGKILL writing {path}"
