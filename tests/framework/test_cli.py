"""The CLI surface: exit codes, one-line errors, plugins, schema, show."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from reparto.framework.registry import Registry
from reparto.framework.testing import run_tree

HERE = Path(__file__).parent
REPO = HERE.parents[1]


def reparto(*args, env=None, cwd=REPO) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "reparto.framework.cli", *map(str, args)],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        cwd=cwd,
        timeout=120,
    )


@pytest.fixture
def plugin_path(tmp_path) -> Path:
    """A site directory holding an installed out-of-tree skill (dist-info + module)."""
    site = tmp_path / "site"
    dist = site / "reparto_wave_plugin-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: reparto-wave-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[reparto.skills]\nbeep = reparto_wave_plugin:Beep\n")
    (site / "reparto_wave_plugin.py").write_text((HERE / "plugin/src/reparto_wave_plugin.py").read_text())
    return site


def test_validate_good_and_bad_exit_codes():
    ok = reparto("validate", HERE / "good_missions/control_only.yaml")
    assert ok.returncode == 0, ok.stderr
    bad = reparto("validate", HERE / "bad_missions/many_errors.yaml", HERE / "bad_missions/python_tag.yaml")
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) >= 4 and all(": error: " in line for line in lines)
    assert "Traceback" not in bad.stderr


@pytest.mark.parametrize(
    "args",
    [
        ("run",),
        ("validate",),
        ("run", "m.yaml", "--seed", "abc"),
        ("frobnicate",),
        ("run", "m.yaml", "--set", "x"),
    ],
)
def test_bad_arguments_exit_2_in_one_line(args, tmp_path):
    (tmp_path / "m.yaml").write_text("mission: m\nblackboard: {x: 1}\ntree: {succeed: {}}\n")
    res = reparto(*args, cwd=tmp_path)
    assert res.returncode == 2, res
    assert "Traceback" not in res.stderr and "error" in res.stderr


def test_run_without_scene_is_invalid_input(tmp_path):
    (tmp_path / "m.yaml").write_text("mission: m\ntree: {succeed: {}}\n")
    res = reparto("run", tmp_path / "m.yaml", "--no-log")
    assert res.returncode == 2 and "needs a mission with a 'scene'" in res.stderr


def test_out_of_tree_skill_is_discovered_listed_and_runs(plugin_path, monkeypatch):
    listed = reparto("skills", env={"PYTHONPATH": str(plugin_path)})
    assert listed.returncode == 0 and "beep" in listed.stdout and "count: integer" in listed.stdout
    monkeypatch.syspath_prepend(str(plugin_path))
    registry = Registry.discover()
    assert "beep" in registry
    trace = run_tree(
        "mission: p\ntree: {sequence: {children: [{beep: {count: 3}}, {check: {key: beeps, value: 3}}]}}\n",
        registry=registry,
        default=None,
    )
    assert trace.result == "SUCCESS" and trace.ticked("beep") == 3


def test_show_draws_the_tree():
    res = reparto("show", HERE / "good_missions/control_only.yaml", "--format", "ascii")
    assert res.returncode == 0
    assert "root" in res.stdout and "fallback_ok" in res.stdout
    dot = reparto("show", HERE / "good_missions/control_only.yaml", "--format", "dot")
    assert dot.returncode == 0 and dot.stdout.lstrip().startswith("digraph")


def test_show_prints_a_folded_description_without_its_final_newline(tmp_path):
    mission = tmp_path / "folded.yaml"
    mission.write_text("mission: folded\ndescription: >\n  Two lines\n  folded into one.\ntree: {wait: {seconds: 1}}\n")
    res = reparto("show", mission, "--format", "ascii")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[0] == "folded: Two lines folded into one."


def test_schema_accepts_good_and_rejects_bad_missions(plugin_path):
    jsonschema = pytest.importorskip("jsonschema")
    import yaml

    res = reparto("schema", env={"PYTHONPATH": str(plugin_path)})
    assert res.returncode == 0
    schema = json.loads(res.stdout)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    good = yaml.safe_load((HERE / "good_missions/control_only.yaml").read_text())
    assert not list(validator.iter_errors(good))
    plugin_mission = {"mission": "p", "tree": {"beep": {"count": 2}}}
    assert not list(validator.iter_errors(plugin_mission))
    for bad in (
        {"mission": "p", "tree": {"beep": {"count": 9}}},
        {"mission": "p", "tree": {"sequence": {"children": "no"}}},
        {"mission": "p", "tree": {"wat": {}}},
        {"mission": "p"},
    ):
        assert list(validator.iter_errors(bad)), bad


def test_skills_json_lists_parameters(plugin_path):
    res = reparto("skills", "--json", env={"PYTHONPATH": str(plugin_path)})
    data = json.loads(res.stdout)
    assert data["beep"]["params"]["count"] == {
        "type": "integer",
        "default": 2,
        "required": False,
        "min": 1,
        "max": 5,
        "choices": None,
        "unit": "",
        "doc": "beeps",
        "refers": None,
    }


def test_cli_numbers_and_start_poses_are_input_errors_before_start_up(tmp_path):
    mission = REPO / "missions" / "navigate.yaml"
    # one case per check; tests/framework/test_arguments.py has the others
    for args, text in (
        (["--seed", "-1"], "argument --seed: the seed must be in 0..4294967295"),
        (["--time-limit", "nan"], "argument --time-limit: the time limit must be"),
        (["--start", "0.05,4,0"], "--start:1:1: error: start 0.05,4,0 puts the robot's footprint inside wall 3"),
    ):
        res = reparto("run", mission, "--no-log", *args)
        assert res.returncode == 2 and text in res.stderr and "Traceback" not in res.stderr, (args, res.stderr)
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    res = reparto("validate", fifo, "/dev/zero", HERE / "bad_missions" / "deep_nesting.yaml")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "is a FIFO" in res.stderr and "is a device" in res.stderr and "nested more than" in res.stderr
    res = reparto("show", HERE / "bad_missions" / "deep_subtrees.yaml")
    assert res.returncode == 2 and "nested more than 32 nodes deep" in res.stderr


def test_a_run_with_bad_input_ends_the_log_process_it_started_and_makes_no_log(tmp_path, capsys):
    """`reparto run` starts the log writer's process before it validates (its
    imports overlap validation and the world); bad input still exits 2 in
    one line, with the process ended and no file made."""
    import multiprocessing

    from reparto.framework.cli import main

    log = tmp_path / "runs" / "log.mcap"
    assert main(["run", str(REPO / "missions" / "navigate.yaml"), "--start", "0.05,4,0", "--log", str(log)]) == 2
    assert "--start:1:1: error: start 0.05,4,0" in capsys.readouterr().err
    assert multiprocessing.active_children() == [] and not log.exists() and not log.parent.exists()
