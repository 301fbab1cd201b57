"""Interrupted writers and bad files: finalized, recoverable, or one clear error."""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from _scripted_delivery import BENCH, delivery_site, delivery_steps, run_delivery
from mcap.writer import Writer
from reparto.framework.commands import replay as replay_cmd
from reparto.framework.commands import report as report_cmd
from reparto.framework.errors import InputError
from reparto.framework.log import LogReader, McapRecorder

WRITER = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, sys.argv[4])
    from _scripted_delivery import delivery_site, run_delivery
    from reparto.framework.log import McapRecorder
    from reparto.framework.observer import TickObserver
    mode, path, n_ready = sys.argv[1], sys.argv[2], int(sys.argv[3])

    class Pace(TickObserver):
        needs_telemetry = False

        def on_tick(self, record, telemetry, blackboard):
            if record.tick == n_ready:
                time.sleep(0.5)  # let the writer thread drain
                print("ready", flush=True)
            if record.tick > n_ready:
                time.sleep(0.001)

    rec = McapRecorder(path, {"seed": 2}, delivery_site(2))
    # "int": SIGINT raises KeyboardInterrupt in the runner; "term": the runner's signal handlers stop the run
    run_delivery([rec, Pace()], seed=2, drive_ticks=100000, handle_signals=mode == "term")
""")


def _start_writer(tmp_path, mode, n_ready=3000):
    path = tmp_path / f"{mode}.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, mode, str(path), str(n_ready), str(BENCH)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "ready"
    return proc, path


def _expected_records(n):
    return [s.record for s in delivery_steps(seed=2, max_ticks=n, drive_ticks=100000)[1]]


def test_sigkill_leaves_every_finished_chunk_readable(tmp_path):
    proc, path = _start_writer(tmp_path, "kill")
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    with LogReader(path) as log:
        assert not log.indexed and log.outcome is None
        assert log.warnings and "no summary" in log.warnings[0]
        ticks = list(log.ticks())
        assert len(ticks) > 1000  # all but the unfinished chunk (~ 512 KiB)
        expected = _expected_records(len(ticks))
        assert [(t.tick, t.t_s, t.root_status, t.nodes) for t in ticks] == [
            (t.tick, t.t_s, t.root_status, t.nodes) for t in expected
        ]
        mid = ticks[len(ticks) // 2]
        assert log.tick(mid.tick) == mid and log.tick_at(mid.t_s) == mid
        assert "robot_pose_est" in log.blackboard_at(mid.t_s)


@pytest.mark.parametrize(
    "mode,sig,reason",
    [("int", signal.SIGINT, "KeyboardInterrupt in tick "), ("term", signal.SIGTERM, "stopped by SIGTERM")],
)
def test_signal_finalizes_the_file(tmp_path, mode, sig, reason):
    proc, path = _start_writer(tmp_path, mode, n_ready=200)
    proc.send_signal(sig)
    proc.wait(20)
    with LogReader(path) as log:
        assert log.indexed and log.warnings == []
        assert log.outcome["status"] == "INTERRUPTED" and log.outcome["reason"].startswith(reason)
        assert log.last_tick() >= 200


def test_exception_finalizes_the_file(tmp_path):
    path = tmp_path / "e.mcap"
    rec = McapRecorder(path, {"seed": 3}, delivery_site(3), threaded=False)
    with pytest.raises(RuntimeError):  # the world fails after tick 49: the runner closes the log, then re-raises
        run_delivery([rec], seed=3, explode_after_tick=49)
    rec.close({"status": "SUCCESS"})  # idempotent: the first outcome stays
    with LogReader(path) as log:
        assert log.indexed and log.outcome["status"] == "ERROR"
        assert log.outcome["reason"] == "RuntimeError: simulator exploded"
        assert log.last_tick() == 49


def test_a_context_managed_recorder_finalizes_on_an_exception(tmp_path):
    path = tmp_path / "c.mcap"
    nodes, steps = delivery_steps(seed=3, max_ticks=50)
    with pytest.raises(RuntimeError):
        with McapRecorder(path, {"seed": 3}, delivery_site(3), threaded=False) as rec:
            rec.write_structure(nodes, 0.0)
            for step in steps:
                rec.write_tick(step.record, step.telemetry, step.blackboard)
            raise RuntimeError("skill exploded")
    with LogReader(path) as log:
        assert log.indexed and log.outcome == {"status": "ERROR", "reason": "RuntimeError: skill exploded"}
        assert log.last_tick() == 49


def test_truncated_log_replays_as_far_as_readable(tmp_path, mission_log, capsys):
    path, _, records = mission_log
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with LogReader(cut) as log:
        assert not log.indexed and "damaged record" in log.warnings[0]
        ticks = list(log.ticks())
        assert 0 < len(ticks) < len(records) and ticks == records[: len(ticks)]
    args = _parse(replay_cmd, ["replay", str(cut), "--at", "10"])
    assert args.func(args) == 0
    out, err = capsys.readouterr()
    assert "tick 200 at 10.000 s" in out and "warning" in err
    args = _parse(report_cmd, ["report", str(cut), "--format", "md"])
    assert args.func(args) == 0
    assert "INCOMPLETE" in capsys.readouterr().out


def _parse(cmd, argv):
    ap = argparse.ArgumentParser()
    cmd.add_parser(ap.add_subparsers())
    return ap.parse_args(argv)


def _other_program_mcap(path):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(library="someone-else")
        cid = w.register_channel("/foo", "json", 0)
        w.add_message(cid, 1, b"{}", 1)
        w.finish()


@pytest.mark.parametrize(
    "kind,expect",
    [
        ("missing", "no such log file"),
        ("empty", "empty file"),
        ("garbage", "not an MCAP file"),
        ("header_only", "holds no ticks"),
        ("other", "not a Reparto log"),
    ],
)
def test_bad_files_are_one_line_input_errors(tmp_path, mission_log, kind, expect):
    path = tmp_path / f"{kind}.mcap"
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    elif kind == "header_only":
        path.write_bytes(mission_log[0].read_bytes()[:300])
    elif kind == "other":
        _other_program_mcap(path)
    for cmd, argv in ((replay_cmd, ["replay", str(path)]), (report_cmd, ["report", str(path), "--format", "md"])):
        args = _parse(cmd, argv)
        with pytest.raises(InputError) as e:
            args.func(args)
        text = str(e.value)
        assert text.startswith(f"{path}:1:1: error: ") and expect in text and "\n" not in text


def test_replay_cli_prints_tree_blackboard_and_timeline(mission_log, capsys):
    path, nodes, records = mission_log
    args = _parse(replay_cmd, ["replay", str(path), "--tick", "300", "--ascii"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert out.startswith("tick 300 at 15.000 s: root RUNNING")
    assert "--> align_0 [*] -- align_with_aruco: step 13/30" in out
    assert "robot_pose_est : Pose2D(" in out
    args = _parse(replay_cmd, ["replay", str(path), "--timeline", "--node", "align_0", "--ascii"])
    assert args.func(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[-1] if "--" not in ln else ln.split("--")[0].split()[-1] for ln in lines] == [
        "RUNNING",
        "FAILURE",
        "RUNNING",
        "SUCCESS",
    ]
    args = _parse(replay_cmd, ["replay", str(path), "--timeline", "--node", "nope"])
    with pytest.raises(InputError, match="no node named 'nope'"):
        args.func(args)


def test_report_html_is_self_contained(failed_log, tmp_path):
    path, _, _ = failed_log
    out = tmp_path / "r.html"
    args = _parse(report_cmd, ["report", str(path), "-o", str(out)])
    assert args.func(args) == 0
    page = out.read_text()
    assert page.count("data:image/png;base64,") == 3 and "http" not in page.replace("http-equiv", "")
    assert "FAILURE" in page and "place_1" in page and "marker not found" in page


def test_report_markdown_names_failure_chain_and_counts(failed_log, capsys):
    path, _, _ = failed_log
    args = _parse(report_cmd, ["report", str(path), "--format", "md"])
    assert args.func(args) == 0
    md = capsys.readouterr().out
    chain = md.split("## Failure chain")[1].split("##")[0]
    assert [ln.strip().split(" ")[1] for ln in chain.strip().splitlines()] == ["mission", "deliver_1", "place_1"]
    assert "place: marker not found" in chain
    assert "- **retries**: 1" in md and "- **outcome**: FAILURE" in md
    assert "| align_0 | align_with_aruco | 2 | 1 |" in md


def test_recover_rewrites_a_truncated_log_as_indexed(tmp_path, mission_log):
    from reparto.framework.log.recover import recover

    path, _, records = mission_log
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.5)])
    fixed = tmp_path / "fixed.mcap"
    assert recover(cut, fixed) > 100
    with LogReader(cut) as a, LogReader(fixed) as b:
        assert b.indexed and not a.indexed
        ticks = list(b.ticks())
        assert ticks == list(a.ticks())
        # the cut may fall between a tick's records (its tree, then its
        # blackboard writes): every tick but the last is whole
        assert ticks[:-1] == records[: len(ticks) - 1]
        assert ticks[-1].nodes == records[len(ticks) - 1].nodes
        assert b.tick(ticks[-1].tick) == ticks[-1]
