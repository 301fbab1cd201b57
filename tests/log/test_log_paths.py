"""Log paths are checked before start-up: one line each, nothing overwritten
that the user did not name, reports named after their logs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _scripted_delivery import record_delivery
from reparto.framework.errors import InputError
from reparto.framework.log.paths import check_log_path, default_log_path, report_path_for

REPO = Path(__file__).parents[2]


def _error(path, **kw) -> str:
    with pytest.raises(InputError) as e:
        check_log_path(path, **kw)
    (line,) = str(e.value).splitlines()
    assert line.startswith("--log:1:1: error: ")
    return line


def test_paths_that_cannot_hold_a_log_are_one_line_errors(tmp_path):
    assert "is a directory" in _error(tmp_path)
    assert "not a Reparto log; not overwriting" in _error("/proc/version")
    assert "file name too long (300 bytes" in _error(tmp_path / ("a" * 295 + ".mcap"))
    assert "lone surrogate" in _error(str(tmp_path / "a\ud800.mcap"))
    os.mkfifo(tmp_path / "fifo")
    assert "not a regular file" in _error(tmp_path / "fifo")
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro" / "sub").write_text("a file where a folder should be")
    assert "ro/sub is not a directory" in _error(tmp_path / "ro" / "sub" / "log.mcap")


def test_an_existing_file_is_never_truncated_and_a_log_only_with_force(tmp_path):
    mission = tmp_path / "mission.yaml"
    mission.write_text("mission: m\n")
    assert "not a Reparto log" in _error(mission) and "not a Reparto log" in _error(mission, force=True)
    assert mission.read_text() == "mission: m\n"
    log = tmp_path / "log.mcap"
    record_delivery(log, max_ticks=5)
    size = log.stat().st_size
    assert "a log already exists here (--force overwrites it)" in _error(log)
    assert check_log_path(log, force=True) == log and log.stat().st_size == size  # untouched until the run
    fresh = tmp_path / "new" / "log.mcap"
    assert check_log_path(fresh) == fresh and not fresh.exists() and not list(fresh.parent.iterdir())


def test_default_folders_are_unique_and_safe_and_reports_follow_their_log(tmp_path, monkeypatch):
    # the folder's name carries the clock's second: held still, so that the
    # second call cannot land in the next second (it did, under load)
    from reparto.framework.log import paths

    class _Still(paths.datetime):
        @classmethod
        def now(cls, tz=None):
            return paths.datetime(2026, 12, 14, 1, 2, 3, tzinfo=tz)

    monkeypatch.setattr(paths, "datetime", _Still)
    name = "a/b\x1b[2J" + "x" * 100_000 + "\ud800"
    first = default_log_path(name, tmp_path)
    assert first.parent.name.startswith("20261214-010203-")
    assert first.name == "log.mcap" and len(first.parent.name) < 100 and "/" not in first.parent.name[15:]
    first.parent.mkdir()
    second = default_log_path(name, tmp_path)
    assert second != first and second.parent.name == first.parent.name + "-2"
    assert report_path_for(tmp_path / "log.mcap") == tmp_path / "log.report.html"
    assert report_path_for(tmp_path / "b.mcap") != report_path_for(tmp_path / "c.mcap")


def test_run_refuses_the_mission_file_as_its_log_before_start_up(tmp_path):
    mission = tmp_path / "m.yaml"
    text = (REPO / "missions/navigate.yaml").read_text().replace("scene: office", f"scene: {REPO}/scenes/office.yaml")
    mission.write_text(text)
    res = subprocess.run(
        [sys.executable, "-m", "reparto.framework.cli", "run", str(mission), "--log", str(mission)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip() == f"--log:1:1: error: {mission}: exists and is not a Reparto log; not overwriting it"
    assert mission.read_text() == text
