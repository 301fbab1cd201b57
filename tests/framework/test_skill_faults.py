"""Skills that misbehave in the ways a tree cannot recover from in-band:
the run still ends truthfully, in the outcome and the log."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from reparto.framework.mission import parse_mission
from reparto.framework.observer import TickObserver
from reparto.framework.registry import Registry
from reparto.framework.runner import Runner
from reparto.framework.skill import Skill, Status

REPO = Path(__file__).parents[2]


class BadSetup(Skill):
    """setup_skill raises (a model file that is missing)."""

    name = "bad_setup"

    def setup_skill(self):
        raise FileNotFoundError("model.onnx")

    def on_tick(self):
        return Status.SUCCESS


class Quit(Skill):
    """Raises SystemExit (or KeyboardInterrupt) on its second tick."""

    name = "quit"

    def on_start(self):
        self.n = 0

    def on_tick(self):
        self.n += 1
        if self.n == 2:
            raise SystemExit(3) if self.name == "quit" else KeyboardInterrupt
        return Status.RUNNING


class Interrupt(Quit):
    name = "interrupt"


class Closing(TickObserver):
    def __init__(self):
        self.ticks, self.outcome = 0, None

    def on_tick(self, record, telemetry, blackboard):
        self.ticks += 1

    def on_close(self, outcome):
        self.outcome = outcome.as_dict()


REGISTRY = Registry({c.name: c for c in (BadSetup, Quit, Interrupt)})


def test_an_exception_in_setup_skill_fails_the_node_and_the_tree_recovers():
    mission = parse_mission("mission: t\ntree: {selector: {children: [{bad_setup: {}}, {succeed: {}}]}}\n")
    watcher = Closing()
    runner = Runner(mission, REGISTRY, None, observers=[watcher])
    outcome = runner.run()
    assert outcome.status == "SUCCESS"
    node = next(s for s in runner.tree.skills if s.name == "bad_setup")
    assert node.status == Status.FAILURE and node.failure_reason == "exception"
    assert node.feedback_message == "exception in setup_skill: FileNotFoundError: model.onnx"


@pytest.mark.parametrize(
    "skill,status,reason",
    [
        ("quit", "ERROR", "SystemExit(3) raised in tick 1 (in skill 'quit')"),
        ("interrupt", "INTERRUPTED", "KeyboardInterrupt in tick 1 (in skill 'interrupt')"),
    ],
)
def test_a_skill_raising_systemexit_or_keyboardinterrupt_is_recorded_as_such(skill, status, reason):
    watcher = Closing()
    outcome = Runner(parse_mission(f"mission: t\ntree: {{{skill}: {{}}}}\n"), REGISTRY, None, observers=[watcher]).run()
    assert (outcome.status, outcome.reason, outcome.ticks) == (status, reason, 1)
    assert watcher.ticks == 1 and watcher.outcome["status"] == status and watcher.outcome["reason"] == reason


STUCK = textwrap.dedent("""
    import sys, time
    from reparto.framework.log import ProcessRecorder
    from reparto.framework.mission import parse_mission
    from reparto.framework.registry import Registry
    from reparto.framework.runner import Runner
    from reparto.framework.skill import Skill, Status

    class Stuck(Skill):
        name = "stuck"
        def on_start(self):
            self.n = 0
        def on_tick(self):
            self.n += 1
            if self.n == 5:
                print("stuck", flush=True)
                while True:  # never returns
                    time.sleep(0.01)
            return Status.RUNNING

    if __name__ == "__main__":
        rec = ProcessRecorder(sys.argv[1], {"mission_name": "stuck"}, None)
        outcome = Runner(parse_mission("mission: stuck\\ntree: {stuck: {}}\\n"), Registry({"stuck": Stuck}), None,
                         observers=[rec]).run(handle_signals=True)
        print(outcome.status, outcome.reason, flush=True)
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_second_signal_ends_a_tick_that_never_returns_and_the_log_is_finalized(tmp_path, sig):
    from reparto.framework.log import LogReader

    script, log = tmp_path / "stuck.py", tmp_path / "log.mcap"
    script.write_text(STUCK)
    proc = subprocess.Popen([sys.executable, str(script), str(log)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "stuck"
    proc.send_signal(sig)
    time.sleep(0.5)
    assert proc.poll() is None  # the first signal waits for the tick to end
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=60)
    name = signal.Signals(sig).name
    assert proc.returncode == 0
    assert (
        out.strip() == f"INTERRUPTED stopped by a second {name} while a tick did not end in tick 4 (in skill 'stuck')"
    )
    with LogReader(log) as reader:
        assert reader.indexed and reader.outcome["status"] == "INTERRUPTED"
        assert f"second {name}" in reader.outcome["reason"] and reader.last_tick() == 3


def test_ctrl_c_during_start_up_exits_cleanly(tmp_path):
    """Ctrl-C once SAPIEN is loaded (its teardown in a half-built world
    segfaulted: exit 139). Ctrl-C is repeated every 0.5 s until the process
    ends: one was once seen lost inside the renderer's start-up under load."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "reparto.framework.cli", "run", "missions/navigate.yaml", "--no-log"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    maps = Path(f"/proc/{proc.pid}/maps")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and "sapien" not in maps.read_text():
        time.sleep(0.05)
    time.sleep(0.3)  # inside SAPIEN's start-up
    while proc.poll() is None and time.monotonic() < deadline + 60:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(0.5)
        except subprocess.TimeoutExpired:
            pass
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, (proc.returncode, out, err)  # not -11 (segfault)
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1:] == ["reparto run: interrupted"] or "INTERRUPTED" in out, (out, err)
