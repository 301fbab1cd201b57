"""The recorder in a child process writes what the in-process one writes,
and finalizes the log even when the mission's process is killed."""

from __future__ import annotations

import multiprocessing
import signal
import subprocess
import sys
import textwrap
from collections import defaultdict

import pytest
from _scripted_delivery import BENCH, record_delivery
from mcap.reader import make_reader
from reparto.framework.launch import MissionRun, prepare
from reparto.framework.log import LogReader
from reparto.framework.log.process import SEND_EVERY_TICKS


def messages_by_topic(path) -> dict[str, list[tuple[int, bytes]]]:
    out = defaultdict(list)
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            out[channel.topic].append((message.log_time, message.data))
    return dict(out)


def test_process_recorder_writes_the_same_messages_as_the_in_process_one(tmp_path):
    _, records = record_delivery(tmp_path / "in.mcap", threaded=False, frames=True)
    _, records2 = record_delivery(tmp_path / "child.mcap", process=True, frames=True)
    assert records2 == records
    here, there = messages_by_topic(tmp_path / "in.mcap"), messages_by_topic(tmp_path / "child.mcap")
    assert set(here) == set(there) and len(here["/tree/ticks"]) == len(records)
    for topic in here:
        assert here[topic] == there[topic], topic
    with LogReader(tmp_path / "child.mcap") as log:
        assert log.indexed and log.outcome["status"] == "SUCCESS"


PARENT = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[2])
    from _scripted_delivery import delivery_site, run_delivery
    from reparto.framework.log import ProcessRecorder
    from reparto.framework.observer import TickObserver

    class Ready(TickObserver):
        needs_telemetry = False

        def on_tick(self, record, telemetry, blackboard):
            if record.tick == 500:
                print("ready", flush=True)

    if __name__ == "__main__":
        rec = ProcessRecorder(sys.argv[1], {"seed": 2}, delivery_site(2))
        run_delivery([rec, Ready()], seed=2, drive_ticks=100000)
""")


def test_a_killed_mission_process_still_leaves_a_finalized_log(tmp_path):
    path, script = tmp_path / "killed.mcap", tmp_path / "parent.py"
    script.write_text(PARENT)
    proc = subprocess.Popen([sys.executable, str(script), str(path), str(BENCH)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    deadline_s = 30
    import time

    t0 = time.monotonic()
    while time.monotonic() - t0 < deadline_s:
        try:
            log = LogReader(path)
            if log.indexed:
                break
            log.close()
        except Exception:  # noqa: BLE001 - still being written
            pass
        time.sleep(0.2)
    with LogReader(path) as log:
        assert log.indexed
        assert log.outcome["status"] == "INTERRUPTED" and "died" in log.outcome["reason"]
        assert log.last_tick() >= 500 - SEND_EVERY_TICKS  # the ticks not yet sent when it died are lost


def test_a_world_that_fails_to_build_leaves_no_log_and_no_log_process(tmp_path, monkeypatch):
    """The log process starts while the world is built (MissionRun.run); when
    the world cannot be built, it ends before opening any file."""

    def broken(self, warm_renderer=True):
        raise RuntimeError("no world today")

    run = prepare(BENCH.parent / "missions" / "deliver_parcel.yaml", seed=0)
    monkeypatch.setattr(MissionRun, "make_backend", broken)
    with pytest.raises(RuntimeError, match="no world today"):
        run.run(log=tmp_path / "run" / "log.mcap")
    assert not (tmp_path / "run").exists()
    assert multiprocessing.active_children() == []
