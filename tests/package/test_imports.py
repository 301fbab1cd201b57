"""Imports on demand: what each command loads, checked in a fresh interpreter.

Commands that need no world (validate, show, replay, report, skills, schema,
tree tests) must not import the simulator (sapien) or numba, which cost
seconds on a loaded machine; a run must not import the URDF generator's
scipy.spatial. (networkx, which Reparto imports only for the planner
baseline, still loads on a run: SAPIEN's URDF loader imports urchin, which
imports it.)
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SIMULATOR = ("sapien", "numba")
RUN_EXTRAS = ("scipy.spatial",)

PROBE = """
import json, sys
{body}
json.dump(sorted(m for m in {watched!r} if m in sys.modules), open({out!r}, "w"))
"""

CLI = """
from reparto.framework.cli import main
code = main({argv!r})
assert code == {expect}, code
"""


def loaded_after(body: str, watched: tuple[str, ...], tmp_path: Path, timeout: float = 300) -> list[str]:
    """Run ``body`` in a fresh interpreter; which of ``watched`` it imported."""
    out = tmp_path / "modules.json"
    res = subprocess.run(
        [sys.executable, "-c", PROBE.format(body=body, watched=watched, out=str(out))],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def log_file(tmp_path_factory) -> Path:
    from _scripted_delivery import record_delivery

    path = tmp_path_factory.mktemp("log") / "log.mcap"
    record_delivery(str(path), max_ticks=200)
    return path


@pytest.mark.parametrize(
    "argv",
    [
        ["validate", "missions/deliver_parcel.yaml", "missions/navigate_blocked.yaml"],
        ["show", "missions/deliver_two_parcels.yaml"],
        ["skills"],
        ["schema"],
        ["--help"],
    ],
)
def test_commands_without_a_world_do_not_import_the_simulator(argv, tmp_path):
    expect = 2 if argv == ["--help"] else 0
    body = (
        CLI.format(argv=argv, expect=expect)
        if argv != ["--help"]
        else ("from reparto.framework.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n")
    )
    assert loaded_after(body, SIMULATOR, tmp_path) == []


@pytest.mark.parametrize("command", ["replay", "report"])
def test_log_commands_do_not_import_the_simulator(command, log_file, tmp_path):
    argv = [command, str(log_file)] + (["-o", str(tmp_path / "r.html")] if command == "report" else [])
    assert loaded_after(CLI.format(argv=argv, expect=0), SIMULATOR, tmp_path) == []


def test_tree_tests_do_not_import_the_simulator(tmp_path):
    body = (
        "from reparto.framework.testing import run_tree\n"
        "trace = run_tree('missions/deliver_parcel.yaml')\n"
        "assert trace.outcome.status == 'SUCCESS', trace.outcome\n"
    )
    assert loaded_after(body, SIMULATOR, tmp_path) == []


@pytest.mark.world
@pytest.mark.slow
def test_a_run_does_not_import_scipy_spatial(tmp_path):
    argv = ["run", "missions/navigate.yaml", "--time-limit", "2", "--no-log", "--quiet"]
    body = f"from reparto.framework.cli import main\nmain({argv!r})\n"
    assert loaded_after(body, SIMULATOR + RUN_EXTRAS, tmp_path, timeout=600) == sorted(SIMULATOR)
