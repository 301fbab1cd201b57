"""End to end: the shipped delivery missions through the runner and the CLI,
graded by ground truth (read here, never by the skills)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reparto.framework.launch import prepare
from reparto.framework.log import LogReader
from reparto.framework.scene import load_scene

pytestmark = [pytest.mark.world, pytest.mark.slow]

REPO = Path(__file__).parents[2]
sys.path.insert(0, str(REPO / "bench"))
from mission import GradingBackend, delivered  # noqa: E402  (the benchmark's own grader)


def final_object_poses(reader: LogReader) -> dict[str, np.ndarray]:
    """The last true world pose (4x4, translation only) of each parcel in the log's /tf."""
    poses = {}
    for _t, msg in reader.decoded("/tf"):
        for tf in msg.transforms:
            if tf.parent_frame_id == "world" and tf.child_frame_id.startswith("parcel_"):
                T = np.eye(4)
                T[:3, 3] = tf.translation.x, tf.translation.y, tf.translation.z
                poses[tf.child_frame_id] = T
    return poses


def run_graded(mission_file: str, seed: int, **overrides):
    run = prepare(REPO / "missions" / mission_file, seed=seed, overrides=overrides or None)
    backend = GradingBackend(run.make_backend(warm_renderer=False))
    outcome = run.run(backend=backend)
    return run.mission, run.scene, backend, outcome


def test_deliver_parcel_moves_parcel_7_to_table_c():
    mission, scene, backend, outcome = run_graded("deliver_parcel.yaml", seed=0)
    assert outcome.status == "SUCCESS", outcome.failure_chain
    assert delivered(backend.final_objects, scene, 7, "table_C")
    assert not delivered(backend.final_objects, scene, 7, "table_A")


def test_parameters_choose_another_parcel_and_tables():
    mission, scene, backend, outcome = run_graded(
        "deliver_parcel.yaml", seed=1, parcel=12, pickup="table_B", dropoff="table_D"
    )
    assert outcome.status == "SUCCESS", outcome.failure_chain
    assert delivered(backend.final_objects, scene, 12, "table_D")


def test_cli_run_writes_a_log_that_replays_and_reports(tmp_path):
    log = tmp_path / "run" / "log.mcap"
    res = subprocess.run(
        [sys.executable, "-m", "reparto.framework.cli", "run", "missions/deliver_known_start.yaml", "--log", str(log)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert (tmp_path / "run" / "log.report.html").is_file()
    reader = LogReader(log)
    assert reader.outcome["status"] == "SUCCESS"
    # graded by the true parcel poses the log recorded, not by what the run printed
    scene = load_scene(REPO / "scenes" / "office.yaml")
    objects = final_object_poses(reader)
    assert delivered(objects, scene, 7, "table_C") and not delivered(objects, scene, 7, "table_A")
    assert any(n.kind == "pick" for n in reader.structure_at())
    at = subprocess.run(
        [sys.executable, "-m", "reparto.framework.cli", "replay", str(log), "--at", "30"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert at.returncode == 0 and "deliver" in at.stdout


def test_sigint_stops_the_mission_and_finalizes_the_log(tmp_path):
    """Ctrl-C mid-run, with ``--foxglove`` serving: the live feed says when
    ticks are running (a client sees tick 10), then SIGINT ends the run as
    INTERRUPTED with a finalized log holding at least the ticks seen."""
    pytest.importorskip("websocket")
    from _foxglove_ws import advertised, connect, messages, subscribe
    from reparto.framework.log.schemas import CHANNELS

    log = tmp_path / "log.mcap"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "reparto.framework.cli",
            "run",
            "missions/deliver_parcel.yaml",
            "--log",
            str(log),
            "--no-report",
            "--realtime",
            "--foxglove",
            "0",
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        lines = []
        for line in proc.stderr:  # the URL is printed before the first tick
            lines.append(line)
            if line.startswith("foxglove: live at "):
                break
        else:
            pytest.fail("no foxglove URL printed:\n" + "".join(lines))
        url = line.split()[3]
        assert url.startswith("ws://127.0.0.1:")  # loopback unless asked
        ws = connect(url, timeout_s=60)
        try:
            subs = subscribe(ws, advertised(ws, len(CHANNELS)), ["/tree/ticks"])
            seen = 0
            for _topic, _ns, payload in messages(ws, subs):
                seen = json.loads(payload)["tick"]
                if seen >= 10:
                    break
        finally:
            ws.close()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 1, out + err
    assert "INTERRUPTED" in out and "Traceback" not in err
    reader = LogReader(log)
    assert reader.indexed and reader.outcome["status"] == "INTERRUPTED"
    assert reader.last_tick() >= seen


@pytest.mark.parametrize(
    "mission_file, deliveries",
    [
        ("deliver_two_parcels.yaml", [(7, "table_C"), (12, "table_D")]),
        ("deliver_blocked_corridor.yaml", [(7, "table_D")]),
        ("deliver_kidnapped.yaml", [(12, "table_D")]),
    ],
)
def test_fault_and_multi_parcel_missions_deliver(mission_file, deliveries):
    mission, scene, backend, outcome = run_graded(mission_file, seed=0)
    assert outcome.status == "SUCCESS", outcome.failure_chain
    for parcel, table in deliveries:
        assert delivered(backend.final_objects, scene, parcel, table), (parcel, table)
    # every scene event due before the mission ended fired, and nothing else
    fired = [e.kind for e in backend.inner.fired_events]
    assert fired == [e.kind for e in scene.events if e.at_s <= outcome.sim_time_s]
    assert fired[:1] == (["kidnap"] if mission_file == "deliver_kidnapped.yaml" else [])
