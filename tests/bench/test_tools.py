"""tools/ab_mission_cpu.py, tools/ab_filter_cpu.py, tools/ab_page_cpu.py, tools/ir_log_cost.py,
tools/ir_step_cost.py: bad arguments get one line and exit 2, before any run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def run(tool: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(REPO / "tools" / tool), *args], capture_output=True, text=True, timeout=60
    )


@pytest.mark.parametrize(
    "tool, needs",
    [
        ("ab_mission_cpu.py", "framework/launch.py"),
        ("ab_filter_cpu.py", "skills/lib/mcl.py or framework/sim/laser.py"),
        ("ir_log_cost.py", "framework/log/wire.py"),
        ("ir_step_cost.py", "framework/sim/backend.py"),
        ("ab_page_cpu.py", "framework/view/static/index.html"),
    ],
)
def test_a_directory_that_is_no_checkout_is_refused(tmp_path, tool, needs):
    out = run(tool, str(tmp_path))
    assert out.returncode == 2
    assert out.stderr.strip() == f"{tmp_path}:1:1: error: not a Reparto checkout (no {needs})"
    assert out.stdout == ""


@pytest.mark.parametrize("tool", ["ab_mission_cpu.py", "ab_filter_cpu.py", "ab_page_cpu.py"])
def test_no_rounds_is_refused(tool):
    out = run(tool, str(REPO), "--rounds", "0")
    assert out.returncode == 2
    assert out.stderr.strip() == "--rounds:1:1: error: at least one round, not 0"
    assert out.stdout == ""


def test_log_runs_only_the_benchmarks_mission():
    out = run("ab_mission_cpu.py", str(REPO), "--log", "--mission", "missions/other.yaml")
    assert out.returncode == 2
    assert out.stderr.strip() == "--mission:1:1: error: --log runs bench/mission.py's mission, not missions/other.yaml"


def test_fewer_ticks_than_one_send_are_refused():
    out = run("ir_log_cost.py", str(REPO), "--ticks", "5")
    assert out.returncode == 2
    assert out.stderr.strip() == "--ticks:1:1: error: at least 20 ticks (one send), not 5"


def test_fewer_steps_than_ten_are_refused():
    out = run("ir_step_cost.py", str(REPO), "--steps", "3")
    assert out.returncode == 2
    assert out.stderr.strip() == "--steps:1:1: error: at least 10 steps, not 3"


def test_the_page_tool_needs_a_log(tmp_path):
    out = run("ab_page_cpu.py", str(REPO), "--log", str(tmp_path / "none.mcap"))
    assert out.returncode == 2
    assert out.stderr.strip() == f"{tmp_path / 'none.mcap'}:1:1: error: no such log (--log LOG: a Reparto log to draw)"
