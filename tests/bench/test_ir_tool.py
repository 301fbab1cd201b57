"""tools/ir_log_cost.py: bad arguments get one line and exit 2, before any run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "tools" / "ir_log_cost.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(TOOL), *args], capture_output=True, text=True, timeout=60)


def test_a_directory_that_is_no_checkout_is_refused(tmp_path):
    out = run(str(tmp_path))
    assert out.returncode == 2
    assert out.stderr.strip() == f"{tmp_path}:1:1: error: not a Reparto checkout (no framework/log/wire.py)"
    assert out.stdout == ""


def test_fewer_ticks_than_one_send_are_refused():
    out = run(str(TOOL.parents[1]), "--ticks", "5")
    assert out.returncode == 2
    assert out.stderr.strip() == "--ticks:1:1: error: at least 20 ticks (one send), not 5"
