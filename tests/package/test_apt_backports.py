"""tools/apt-backports.sh: the backports suite comes from the machine's own
Debian archive (deb822 or one-line sources), and is added only once."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "tools" / "apt-backports.sh"

pytestmark = pytest.mark.skipif(shutil.which("apt-get") is None, reason="needs apt (Debian)")


def run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    """The script against a fake apt configuration under ``tmp_path``."""
    parts = tmp_path / "sources.list.d"
    parts.mkdir(exist_ok=True)
    env = os.environ | {"REPARTO_APT_CODENAME": "bookworm", "REPARTO_APT_SOURCE_FILE": str(parts / "reparto.sources")}
    return subprocess.run(
        [
            "sh",
            str(SCRIPT),
            *args,
            "-o",
            f"Dir::Etc::sourcelist={tmp_path / 'sources.list'}",
            "-o",
            f"Dir::Etc::sourceparts={parts}",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_deb822_mirror_is_reused(tmp_path):
    (tmp_path / "sources.list.d").mkdir()
    (tmp_path / "sources.list.d" / "debian.sources").write_text(
        "Types: deb\nURIs: http://mirror.lan/debian\nSuites: bookworm bookworm-updates\nComponents: main\n\n"
        "Types: deb\nURIs: http://mirror.lan/debian-security\nSuites: bookworm-security\nComponents: main\n"
    )
    res = run(tmp_path, "--print")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == [
        "Types: deb",
        "URIs: http://mirror.lan/debian/",
        "Suites: bookworm-backports",
        "Components: main",
    ]


def test_one_line_sources_list_is_read_and_the_source_written_once(tmp_path):
    (tmp_path / "sources.list").write_text("deb [arch=amd64] http://ftp.example.org/debian bookworm main contrib\n")
    first = run(tmp_path)
    assert first.returncode == 0, first.stderr
    written = (tmp_path / "sources.list.d" / "reparto.sources").read_text()
    assert "URIs: http://ftp.example.org/debian/\nSuites: bookworm-backports\n" in written
    second = run(tmp_path)
    assert second.returncode == 0 and "already configured" in second.stdout
    assert (tmp_path / "sources.list.d" / "reparto.sources").read_text() == written


def test_no_debian_source_is_an_error(tmp_path):
    (tmp_path / "sources.list").write_text("deb http://example.org/other stable main\n")
    res = run(tmp_path, "--print")
    assert res.returncode == 1 and "no 'bookworm' source" in res.stderr
