"""Write a mocked-skill mission, read it back: identical tick by tick."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _scripted_delivery import record_delivery as record_mission
from reparto.framework.log import LogReader
from reparto.framework.world import Pose2D


def test_every_tick_reads_back_identical(mission_log):
    path, nodes, records = mission_log
    with LogReader(path) as log:
        assert log.indexed and log.warnings == []
        back = list(log.ticks())
        assert len(back) == len(records) > 1000
        for want, got in zip(records, back):
            assert got == want, f"tick {want.tick} differs"
        assert log.structure_at() == nodes
        assert log.outcome["status"] == "SUCCESS" and log.outcome["ticks"] == str(len(records))
        assert log.run_info["seed"] == "1" and log.run_info["scene"] == "synthetic"


def test_unthreaded_writer_writes_the_same_ticks(tmp_path, mission_log):
    _, _, records = mission_log
    _, records2 = record_mission(tmp_path / "u.mcap", threaded=False, frames=True)
    with LogReader(tmp_path / "u.mcap") as log:
        assert list(log.ticks()) == records2 == records


def test_seek_by_tick_and_time(mission_log):
    path, _, records = mission_log
    rng = np.random.default_rng(3)
    with LogReader(path) as log:
        for n in rng.integers(0, len(records), 20):
            assert log.tick(int(n)) == records[n]
            t = records[n].t_s + 0.01  # between ticks: the tick before
            assert log.tick_at(t) == records[n]
        assert log.tick_at(-5.0) == records[0]
        assert log.first_tick() == 0 and log.last_tick() == records[-1].tick


def test_blackboard_at_equals_replayed_writes(mission_log):
    path, _, records = mission_log
    with LogReader(path) as log:
        state = {"parcel": 7, "dropoff": "table_C"}
        checks = {5, 99, 500, 777, len(records) - 1}
        for r in records:
            state.update(r.blackboard)
            if r.tick in checks:
                got = log.blackboard_at(r.t_s)
                assert got == dict(sorted(state.items())), f"tick {r.tick}"
        est = log.blackboard_at(records[700].t_s)["robot_pose_est"]
        assert isinstance(est, Pose2D)
        particles = log.blackboard_at(1.0)["particles"]
        assert particles["__type__"] == "ndarray" and particles["shape"] == [1000, 3]
        assert math.isfinite(particles["mean"])


def test_tick_that_does_not_exist_is_an_input_error(mission_log):
    from reparto.framework.errors import InputError

    path, _, records = mission_log
    with LogReader(path) as log, pytest.raises(InputError, match="no tick"):
        log.tick(len(records) + 10)


def test_same_records_give_same_tick_bytes(tmp_path):
    record_mission(tmp_path / "a.mcap", seed=4, max_ticks=400)
    record_mission(tmp_path / "b.mcap", seed=4, max_ticks=400, threaded=False)
    streams = []
    for name in ("a.mcap", "b.mcap"):
        with LogReader(tmp_path / name) as log:
            streams.append([(ns, d) for _t, ns, _s, d in log.raw(["/tree/ticks", "/blackboard"])])
    assert len(streams[0]) > 400 and streams[0] == streams[1]
    record_mission(tmp_path / "c.mcap", seed=5, max_ticks=400)
    with LogReader(tmp_path / "c.mcap") as log:
        other = [(ns, d) for _t, ns, _s, d in log.raw(["/tree/ticks", "/blackboard"])]
    assert other != streams[0]  # a different seed changes the blackboard
