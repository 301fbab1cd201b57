"""``reparto batch`` on Ray: a local batch with faults, the tick stream
against ``reparto run``, Ctrl-C and --resume, and a two-node cluster on
loopback. The runs are a two-second mission in the office (the real world,
seeded start and sensor noise), so the Ray and SAPIEN start-up dominate.

Another Ray on the machine (a neighbour's batch, a ``ray start``) can
neither break these tests nor be joined by them: the module keeps Ray's
files (sessions, sockets, the "current cluster" address file) in a
directory of its own (``RAY_TMPDIR``), its clusters take no fixed port, and
a stranger runs beside it the whole time, named by ``RAY_ADDRESS`` and by
the address file, which the local batches must not join. Whatever the
module started is gone when it ends (checked)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from reparto.framework.batch.engine import loopback_only, read_rows, run_batch  # noqa: E402
from reparto.framework.batch.worker import RunWorker  # noqa: E402
from reparto.framework.log import LogReader  # noqa: E402

pytestmark = [pytest.mark.world, pytest.mark.slow]

HERE = Path(__file__).parent
REPO = HERE.parents[1]
WAIT = HERE / "wait_in_office.yaml"
CRASH_SEED, HANG_SEED = 4, 5


class FaultyWorker(RunWorker):
    """Kills its own process on CRASH_SEED (after a word on stderr) and
    never returns on HANG_SEED; runs the others normally."""

    def _run(self, s, run_id, keep_logs, expect):
        if s.seed == CRASH_SEED:
            os.write(2, b"segfault-like death of the worker\n")
            os.kill(os.getpid(), signal.SIGKILL)
        if s.seed == HANG_SEED:
            time.sleep(3600)
        return super()._run(s, run_id, keep_logs, expect)


def batch_file(tmp_path: Path, seeds: str, **extra) -> Path:
    p = tmp_path / "wait.yaml"
    lines = ["batch: wait", f"mission: {WAIT}", f"seeds: {seeds}", "keep_logs: all"] + [
        f"{k}: {v}" for k, v in extra.items()
    ]
    p.write_text("\n".join(lines) + "\n")
    return p


def process_tree(root_pid: int) -> set[int]:
    """``root_pid`` and its descendants, from /proc."""
    children: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            children.setdefault(int(stat.rsplit(")", 1)[1].split()[1]), []).append(int(d))
    pids, todo = set(), [root_pid]
    while todo:
        pid = todo.pop()
        pids.add(pid)
        todo += children.get(pid, [])
    return pids


def listening_sockets(root_pid: int, besides: int | None = None) -> list[tuple[str, int, int]]:
    """(address, port, pid) of every listening TCP socket of ``root_pid``
    and its descendants but ``besides``' tree, from /proc (no ``ss``
    needed); IPv4-mapped IPv6 addresses are given as IPv4."""
    import ipaddress

    pids = process_tree(root_pid) - (process_tree(besides) if besides is not None else set())
    owner = {}
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
                if target.startswith("socket:["):
                    owner[int(target[8:-1])] = pid
        except OSError:
            continue
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            if f[3] != "0A" or int(f[9]) not in owner:  # 0A: LISTEN
                continue
            hex_addr, hex_port = f[1].split(":")
            raw = bytes.fromhex(hex_addr)
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))  # /proc: 32-bit words, host order
            addr = ipaddress.ip_address(raw)
            if isinstance(addr, ipaddress.IPv6Address) and addr.ipv4_mapped:
                addr = addr.ipv4_mapped
            found.append((str(addr), int(hex_port, 16), owner[int(f[9])]))
    return found


def ours(marker: str) -> list[int]:
    """The processes whose command line names ``marker`` (this module's Ray directory)."""
    found = []
    for d in os.listdir("/proc"):
        if d.isdigit() and int(d) != os.getpid():
            try:
                if marker.encode() in Path(f"/proc/{d}/cmdline").read_bytes():
                    found.append(int(d))
            except OSError:
                continue
    return found


STRANGER = """
import sys
from ray.cluster_utils import Cluster
from reparto.framework.batch.engine import loopback_only
with loopback_only():
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False,
        "object_store_memory": 80 * 1024 * 1024, "dashboard_agent_listen_port": 0})
print(c.address, c.head_node.node_id, flush=True)
sys.stdin.read()
c.shutdown()
"""
"""Another program's Ray: a head node that stays up until its stdin closes."""


@pytest.fixture(scope="module", autouse=True)
def stranger():
    """This module's own Ray directory, and a stranger's Ray instance in it
    that the environment points at (``RAY_ADDRESS``, and the "current
    cluster" file its ``Cluster`` writes): ``ray.init()`` without an
    address would join it. Yields ``(process, address, node_id)``; at the
    end the stranger is stopped and nothing this module started may be left."""
    ray_dir = tempfile.mkdtemp(prefix="rb-", dir="/tmp")  # short: Ray's socket paths must fit in 107 bytes
    env = pytest.MonkeyPatch()
    env.setenv("RAY_TMPDIR", ray_dir)
    env.delenv("RAY_ADDRESS", raising=False)
    proc = subprocess.Popen(
        [sys.executable, "-c", STRANGER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO
    )
    try:
        address, node_id = proc.stdout.readline().split()
        env.setenv("RAY_ADDRESS", address)
        yield proc, address, node_id
    finally:
        proc.stdin.close()
        proc.wait(timeout=60)
        env.undo()
        deadline = time.monotonic() + 30
        while ours(ray_dir) and time.monotonic() < deadline:
            time.sleep(0.5)
        left = ours(ray_dir)
        for pid in left:  # so that nothing is left, even when the check below fails
            os.kill(pid, signal.SIGKILL)
        shutil.rmtree(ray_dir, ignore_errors=True)
        assert not left, f"processes of this module's Ray left running: {left}"


def noting_sockets(into: list, besides: int | None = None):
    """An ``on_row`` callback that notes this process tree's listening
    sockets once, while Ray's processes are up (not those of the
    ``besides`` process tree: the stranger)."""

    def note(*_row):
        if not into:
            into.extend(listening_sockets(os.getpid(), besides))

    return note


@pytest.fixture(scope="module")
def local(tmp_path_factory, stranger):
    """Seeds 0-5 on a local instance with 2 workers; 4 crashes, 5 hangs,
    while the stranger runs and the environment names it. While it runs,
    the listening sockets of Ray's processes are noted."""
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    tmp = tmp_path_factory.mktemp("local")
    sockets: list = []

    result = run_batch(
        batch_file(tmp, "0..5", hang_timeout_s=20),
        tmp / "out",
        workers=2,
        worker_class=FaultyWorker,
        on_row=noting_sockets(sockets, besides=stranger[0].pid),
    )
    result.sockets = sockets
    return result


def test_a_local_batch_never_joins_a_stranger_ray(local, stranger):
    """The environment names the stranger (``RAY_ADDRESS``, the "current
    cluster" file) and yet the local batch ran on an instance of its own,
    and stopped it."""
    _proc, address, node_id = stranger
    assert os.environ["RAY_ADDRESS"] == address
    nodes = {r["node_id"] for r in local.rows if r.get("node_id")}
    assert nodes and node_id not in nodes, (nodes, node_id)
    assert not ray.is_initialized()


def test_a_local_instance_listens_on_loopback_only(local):
    """Ray's servers (GCS, raylets, workers, agents) of a local batch bind
    to 127.0.0.1, not to all interfaces nor the machine's address."""
    names = {}
    for _addr, _port, pid in local.sockets:
        names[pid] = Path(f"/proc/{pid}/comm").read_text().strip() if Path(f"/proc/{pid}/comm").exists() else "?"
    assert len(local.sockets) >= 3, local.sockets  # the GCS and the raylet at least were seen
    assert {addr for addr, _port, _pid in local.sockets} == {"127.0.0.1"}, [
        (a, p, names.get(pid)) for a, p, pid in local.sockets
    ]


def test_local_batch_grades_every_run_and_survives_a_crash_and_a_hang(local):
    rows = {r["seed"]: r for r in local.rows}
    assert sorted(rows) == [0, 1, 2, 3, 4, 5]
    for seed in range(4):
        assert rows[seed]["status"] == "SUCCESS" and rows[seed]["success"], rows[seed]
        assert rows[seed]["ticks"] == 41 and rows[seed]["sim_time_s"] == pytest.approx(2.0)
        assert rows[seed]["min_clearance_m"] > 0 and not rows[seed]["contact"]
        assert Path(rows[seed]["log"]).is_file()
    assert rows[CRASH_SEED]["status"] == "CRASHED" and not rows[CRASH_SEED]["success"]
    assert "segfault-like death of the worker" in rows[CRASH_SEED]["stderr_tail"]
    assert rows[HANG_SEED]["status"] == "HUNG" and "20 s" in rows[HANG_SEED]["reason"]
    # the workers stayed warm: two processes ran the good runs, at least one more than once
    pids = [rows[s]["pid"] for s in range(4)]
    assert len(set(pids)) <= 3 and len(pids) > len(set(pids))
    out = local.out_dir
    summary = json.loads((out / "summary.json").read_text())
    assert summary["overall"]["runs"] == 6 and summary["overall"]["successes"] == 4
    assert {(c["node"], c["count"]) for c in summary["failure_causes"]} == {("CRASHED", 1), ("HUNG", 1)}
    import pyarrow.parquet as pq

    assert pq.read_table(out / "runs.parquet").num_rows == 6
    import csv

    with open(out / "runs.csv", newline="") as f:
        assert len(list(csv.reader(f))) == 7
    html = (out / "report.html").read_text()
    assert "Wilson" in html and "CRASHED" in html and "data:image/png;base64" in html
    assert "4/6" in (out / "summary.md").read_text()
    assert local.exit_code == 1


def test_a_batch_run_has_the_tick_stream_of_reparto_run(local, tmp_path):
    row = next(r for r in local.rows if r["seed"] == 2)
    log = tmp_path / "cli.mcap"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "reparto.framework.cli",
            "run",
            str(WAIT),
            "--seed",
            "2",
            "--log",
            str(log),
            "--no-report",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )
    assert res.returncode == 0, res.stderr
    assert row["command"].startswith("reparto run ") and "--seed 2" in row["command"]
    # and so does seed 2 run after seed 3 in one worker (in this process: what a
    # worker keeps between runs, its prepared mission and render context, changes nothing)
    worker = RunWorker(str(tmp_path / "worker"), "test")
    spec = {"mission": row["mission_path"], "scene": None, "overrides": {}, "world": {}, "time_limit_s": None}
    first = worker.run(spec | {"seed": 3}, "all", {})
    second = worker.run(spec | {"seed": 2}, "all", {})
    assert first["status"] == second["status"] == "SUCCESS" and len(worker._prepared) == 1
    for got_log in (row["log"], second["log"]):
        a, b = LogReader(got_log), LogReader(log)
        assert list(a.ticks()) == list(b.ticks())
        for topic in ("/scan", "/tf", "/robot/pose_true"):
            got = [m for m in a.raw(topic)]
            want = [m for m in b.raw(topic)]
            assert got and [x[-1] for x in got] == [x[-1] for x in want], topic
    other = LogReader(first["log"])  # a different seed differs (the comparison can fail)
    assert [m[-1] for m in other.raw("/robot/pose_true")] != [m[-1] for m in LogReader(log).raw("/robot/pose_true")]


def test_ctrl_c_writes_partial_results_and_resume_finishes_them(stranger, tmp_path):
    batch = batch_file(tmp_path, "0..5")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "reparto.framework.cli", "batch", str(batch), "-o", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while len(read_rows(out)) < 1 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    done = summary["overall"]["runs"]
    assert summary["interrupted"] and 1 <= done < 6 and summary["planned_runs"] == 6
    res = subprocess.run(cmd + ["--resume"], cwd=REPO, capture_output=True, text=True, timeout=400)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = read_rows(out)
    assert sorted(r["seed"] for r in rows) == [0, 1, 2, 3, 4, 5]  # each once: the done ones were skipped
    assert f"{done} already done" in res.stdout
    assert stranger[2] not in {r["node_id"] for r in rows}  # the CLI, given RAY_ADDRESS, started its own Ray too


def test_two_node_cluster_spreads_runs_and_matches_the_local_batch(local, stranger, tmp_path):
    """Two nodes on this machine, both on loopback (the test sends no
    traffic to the machine's address), joined with ``address=``."""
    from ray.cluster_utils import Cluster

    with loopback_only():
        cluster = Cluster(
            initialize_head=True,
            head_node_args={
                "num_cpus": 1,
                "include_dashboard": False,
                "object_store_memory": 80 * 1024 * 1024,
                "dashboard_agent_listen_port": 0,  # not Ray's fixed default, which a neighbour's instance may hold
            },
        )
    sockets: list = []

    try:
        with loopback_only():
            cluster.add_node(num_cpus=1, object_store_memory=80 * 1024 * 1024)
        cluster.wait_for_nodes()
        assert cluster.address.startswith("127.0.0.1:")
        result = run_batch(
            batch_file(tmp_path, "0..3"),
            tmp_path / "out",
            workers=2,
            address=cluster.address,
            on_row=noting_sockets(sockets, besides=stranger[0].pid),
        )
    finally:
        ray.shutdown()
        cluster.shutdown()
    assert sockets and {addr for addr, _port, _pid in sockets} == {"127.0.0.1"}, sockets
    assert len({r["node_id"] for r in result.rows}) == 2  # both nodes ran runs
    fields = ("status", "ticks", "sim_time_s", "min_clearance_m")
    here = {r["key"]: tuple(r[f] for f in fields) for r in local.rows if r["seed"] < 4}
    there = {r["key"]: tuple(r[f] for f in fields) for r in result.rows}
    assert there == here
