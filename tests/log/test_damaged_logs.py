"""Damaged and spoofed logs (the corpus in bad_logs.py): read around the
damage with a warning, or refused in one line with exit code 2; never a
traceback, whichever command reads them."""

from __future__ import annotations

import pytest
from bad_logs import BAD_LOGS, record_damaged_near_start_unfinalized
from reparto.framework.cli import main
from reparto.framework.log import LogReader

COMMANDS = [
    ["replay"],
    ["replay", "--timeline"],
    ["replay", "--at", "30"],
    ["replay", "--tick", "0"],
    ["report", "--format", "md"],
    ["report", "-o", "{tmp}/r.html"],
]


@pytest.fixture(scope="module")
def bad_logs(mission_log, tmp_path_factory):
    good = mission_log[0]
    folder = tmp_path_factory.mktemp("bad_logs")
    made = {}
    for name, (make, expect) in BAD_LOGS.items():
        path = folder / f"{name}.mcap"
        make(good, path)
        made[name] = (path, expect)
    return made


@pytest.mark.parametrize("name", sorted(BAD_LOGS))
def test_every_command_reads_around_the_damage_or_refuses_in_one_line(name, bad_logs, tmp_path, capsys):
    path, (verdict, text) = bad_logs[name]
    for command in COMMANDS:
        args = [a.format(tmp=tmp_path) for a in command]
        code = main([args[0], str(path), *args[1:]])
        out, err = capsys.readouterr()
        assert "Traceback" not in err and "internal error" not in err, (command, err)
        errors = [line for line in err.splitlines() if ": error: " in line]
        if verdict == "read" or (verdict == "either" and code == 0):
            assert code == 0 and not errors, (command, err)
            if verdict == "read" and (command[-1] == "--timeline" or command[0] == "report"):  # read it all
                assert text in err, (command, err)
        else:
            assert code == 2, (command, out, err)
            assert len(errors) == 1 and any(t in errors[0] for t in text.split("|")), (command, err)
            assert errors[0].startswith(f"{path}:1:1: error: "), errors[0]


def test_ticks_after_a_damaged_record_are_read_as_written(mission_log, tmp_path):
    good, _nodes, records = mission_log
    bad = tmp_path / "bad.mcap"
    record_damaged_near_start_unfinalized(good, bad)
    with LogReader(bad) as log:
        ticks = list(log.ticks())
        assert any("damaged records in bytes" in w for w in log.warnings)
    by_tick = {r.tick: r for r in records}
    assert ticks and all(
        (t.t_s, t.root_status, t.nodes) == (by_tick[t.tick].t_s, by_tick[t.tick].root_status, by_tick[t.tick].nodes)
        for t in ticks
    )
    numbers = [t.tick for t in ticks]
    gap = [b for a, b in zip(numbers, numbers[1:]) if b != a + 1]
    assert len(gap) == 1  # one stretch lost (the damaged chunk) ...
    assert numbers[-1] > gap[0] + 500  # ... and the ticks after it are read


@pytest.mark.parametrize("at", ["nan", "inf", "-inf", "1e400"])
def test_replay_at_a_time_that_is_no_time_is_an_argument_error(mission_log, at, capsys):
    with pytest.raises(SystemExit) as e:
        main(["replay", str(mission_log[0]), f"--at={at}"])
    assert e.value.code == 2
    assert "expected a finite time in seconds" in capsys.readouterr().err
