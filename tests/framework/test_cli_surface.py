"""The CLI's machine and human surface: --json shapes (docs/cli.md), errors
that name the subcommand, help descriptions, replay's time bounds."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
from reparto.framework.cli import main, make_parser

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def log_file(tmp_path_factory) -> Path:
    from _scripted_delivery import record_delivery

    path = tmp_path_factory.mktemp("log") / "log.mcap"
    record_delivery(str(path), max_ticks=300)  # 20 Hz: ticks 0..299, 0..14.95 s
    return path


def cli(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def subcommands(parser: argparse.ArgumentParser, prefix: str = "reparto"):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prefix} {name}", sub
                yield from subcommands(sub, f"{prefix} {name}")


def test_every_subcommand_has_a_description():
    found = dict(subcommands(make_parser()))
    assert {"reparto run", "reparto validate", "reparto scene snapshot", "reparto map build"} <= set(found)
    missing = [name for name, sub in found.items() if not (sub.description or "").strip()]
    assert missing == []


def test_validate_json(capsys):
    code, out, err = cli(capsys, "validate", "--json", REPO / "missions/navigate.yaml", "nosuch.yaml")
    assert code == 2 and err == ""
    doc = json.loads(out)
    assert doc["ok"] is False
    good, bad = doc["missions"]
    assert good == {"path": str(REPO / "missions/navigate.yaml"), "ok": True, "mission": "navigate", "errors": []}
    assert bad["ok"] is False and bad["mission"] is None
    assert bad["errors"] == [{"path": "nosuch.yaml", "line": 1, "col": 1, "message": "no such file", "hint": None}]


def test_validate_json_all_good_exits_0(capsys):
    code, out, _ = cli(capsys, "validate", "--json", "deliver_parcel")
    assert code == 0 and json.loads(out)["ok"] is True


def test_unknown_skill_names_the_subcommand(capsys):
    code, out, err = cli(capsys, "skills", "folow_path")
    assert code == 2 and out == ""
    assert err.startswith("reparto skills: error: no skill named 'folow_path'")
    assert "did you mean 'follow_path'?" in err and "<args>" not in err


def test_skills_json_has_every_builtin(capsys):
    code, out, _ = cli(capsys, "skills", "--json")
    doc = json.loads(out)
    assert code == 0 and {"localize_global", "plan_route", "pick"} <= set(doc)
    assert set(doc["pick"]) == {"doc", "params", "reads", "writes", "failures"}
    assert "grasp_failed" in doc["pick"]["failures"] and "failure_reason" in doc["pick"]["writes"]


def test_skills_failures_prints_the_table_of_codes(capsys):
    code, out, _ = cli(capsys, "skills", "--failures")
    assert code == 0 and out.startswith("| skill | code | when |\n")
    assert "| `follow_path` | `path_blocked` |" in out and "| every skill | `exception` |" in out
    code, out, _ = cli(capsys, "skills", "place", "--failures")
    assert "`not_verified`" in out and "`follow_path`" not in out


@pytest.mark.parametrize("at", ["15.5", "1000", "-0.1"])
def test_replay_at_outside_the_log_is_an_error(capsys, log_file, at):
    code, out, err = cli(capsys, "replay", log_file, "--at", at)
    assert code == 2 and out == ""
    assert err.startswith("reparto replay: error: --at ") and "Traceback" not in err


def test_replay_at_inside_the_log_shows_that_tick(capsys, log_file):
    code, out, _ = cli(capsys, "replay", log_file, "--at", "14.95", "--no-blackboard")
    assert code == 0 and out.startswith("tick 299 at 14.950 s")


def test_replay_json_tick(capsys, log_file):
    code, out, _ = cli(capsys, "replay", log_file, "--tick", "40", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["tick"] == 40 and doc["t_s"] == pytest.approx(2.0)
    assert set(doc) == {"tick", "t_s", "root_status", "nodes", "messages", "blackboard"}
    root = doc["nodes"][0]
    assert root["parent"] is None and root["status"] == doc["root_status"]
    assert {n["status"] for n in doc["nodes"]} <= {"RUNNING", "SUCCESS", "FAILURE", "INVALID", None}
    assert isinstance(doc["blackboard"], dict) and doc["blackboard"]


def test_replay_json_timeline(capsys, log_file):
    code, out, _ = cli(capsys, "replay", log_file, "--timeline", "--json")
    items = json.loads(out)["transitions"]
    assert code == 0 and items[0]["tick"] == 0 and items[0]["before"] == "INVALID"
    assert set(items[0]) == {"tick", "t_s", "node", "name", "before", "after", "feedback"}
    assert [t["t_s"] for t in items] == sorted(t["t_s"] for t in items)


def test_report_json(capsys, log_file):
    code, out, _ = cli(capsys, "report", log_file, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["ticks"] == 300 and doc["duration_s"] == pytest.approx(14.95)
    assert doc["retries"] >= 1  # the scripted delivery's first align fails once
    assert {"log", "status", "reason", "run", "warnings", "chain", "skills", "localization_error", "errors"} <= set(doc)
    assert all(set(s) == {"node", "skill", "attempts", "failures", "time_s"} for s in doc["skills"])
    from reparto.framework.log.paths import report_path_for

    assert not report_path_for(log_file).exists() and not (log_file.parent / "report.html").exists()  # no file
