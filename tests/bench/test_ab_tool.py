"""tools/ab_mission_cpu.py: bad arguments get one line and exit 2, before any run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "tools" / "ab_mission_cpu.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(TOOL), *args], capture_output=True, text=True, timeout=60)


def test_a_directory_that_is_no_checkout_is_refused(tmp_path):
    out = run(str(tmp_path))
    assert out.returncode == 2
    assert out.stderr.strip() == f"{tmp_path}:1:1: error: not a Reparto checkout (no framework/launch.py)"
    assert out.stdout == ""


def test_no_rounds_is_refused():
    out = run(str(TOOL.parents[1]), "--rounds", "0")
    assert out.returncode == 2
    assert out.stderr.strip() == "--rounds:1:1: error: at least one round, not 0"


def test_log_runs_only_the_benchmarks_mission():
    out = run(str(TOOL.parents[1]), "--log", "--mission", "missions/other.yaml")
    assert out.returncode == 2
    assert out.stderr.strip() == "--mission:1:1: error: --log runs bench/mission.py's mission, not missions/other.yaml"
