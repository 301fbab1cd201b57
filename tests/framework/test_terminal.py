"""Text from missions, logs and plugins is printed with its control
characters escaped: a hostile name cannot clear the screen, set the title or
fake an outcome (framework/terminal.py, used by every command)."""

from __future__ import annotations

import re

from reparto.framework.cli import main
from reparto.framework.commands.run import _print_outcome
from reparto.framework.mission import parse_mission
from reparto.framework.runner import Outcome
from reparto.framework.terminal import printable

HOSTILE = r"\e[2J\e]0;owned\a\e[32mmission SUCCESS\e[0m\x9b\u202e"
RAW = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202e]")


def test_printable_escapes_c0_c1_del_bidi_and_surrogates_and_keeps_the_text():
    assert printable("a\x1b[2Jb\x07c\x9bd\x7fe\u202ef\udc80g") == r"a\x1b[2Jb\x07c\x9bd\x7fe\u202ef\udc80g"
    assert printable("one\ntwo\tthree") == r"one\x0atwo\x09three"
    assert printable("one\ntwo\tthree\x1b", multiline=True) == "one\ntwo\tthree\\x1b"
    assert printable("plain text, ünïcode ✓") == "plain text, ünïcode ✓"


def _mission(tmp_path):
    path = tmp_path / "hostile.yaml"
    path.write_text(
        f'mission: "m{HOSTILE}"\ndescription: "d{HOSTILE}"\n'
        f'tree:\n  sequence:\n    name: "root{HOSTILE}"\n    children:\n'
        f'      - succeed: {{name: "leaf{HOSTILE}"}}\n'
    )
    return path


def test_show_and_validate_print_hostile_names_escaped(tmp_path, capsys):
    path = _mission(tmp_path)
    assert main(["show", str(path)]) == 0
    assert main(["validate", str(path)]) == 0
    out, err = capsys.readouterr()
    assert not RAW.search(out + err) and out.count(r"\x1b[2J") >= 3
    bad = tmp_path / "bad.yaml"
    bad.write_text(f'mission: m\ntree: {{"nosuch{HOSTILE}": {{}}}}\n')
    assert main(["validate", str(bad)]) == 2
    out, err = capsys.readouterr()
    assert "error: unknown" in err and r"\x1b[2J" in err and not RAW.search(out + err)


def test_run_outcome_lines_are_escaped(capsys):
    mission = parse_mission(f'mission: "m{HOSTILE}"\ntree: {{succeed: {{}}}}\n'.replace("\\e", "\\x1b"))
    outcome = Outcome(
        "FAILURE",
        "feedback\x1b[2J",
        3,
        0.15,
        0.01,
        [{"id": 0, "name": "n\x1b]0;t\x07", "kind": "sequence", "feedback": "f\x1b[1A"}],
    )
    _print_outcome(outcome, mission, "runs/x\x1b/log.mcap", None, False, 1.0)
    out = capsys.readouterr().out
    assert "\x1b" not in out and out.count(r"\x1b") == 8 and "FAILURE (feedback\\x1b[2J)" in out


def test_replay_prints_names_feedback_messages_and_blackboard_escaped(tmp_path, capsys):
    from reparto.framework.log import McapRecorder
    from reparto.framework.ticks import LogMessage, NodeInfo, NodeTick, TickRecord

    path = tmp_path / "log.mcap"
    evil = "\x1b[2J\x1b]0;owned\x07"
    with McapRecorder(path, {"mission_name": evil}) as rec:
        rec.write_structure([NodeInfo(0, f"root{evil}", "sequence", None)], 0.0)
        rec.write_tick(
            TickRecord(
                0,
                0.0,
                "SUCCESS",
                (NodeTick(0, "SUCCESS", f"done{evil}"),),
                {f"k{evil}": evil},
                (LogMessage("INFO", f"root{evil}", f"line one{evil}\nline two"),),
            ),
            None,
            {f"k{evil}": evil},
        )
    assert main(["replay", str(path)]) == 0
    assert main(["replay", str(path), "--timeline"]) == 0
    out, err = capsys.readouterr()
    assert "\x1b" not in out + err and "\x07" not in out + err
    assert out.count(r"\x1b[2J") >= 5 and "line one\\x1b[2J\\x1b]0;owned\\x07\nline two" in out
