"""An independent reader: the TypeScript ``@mcap/core`` library reads a real log.

A log written by ``reparto run`` (the whole delivery mission, through the
child writer process) is read twice by tests/ts_reader/read_mcap.mjs: every
record in file order (chunk CRCs checked) and every message through the
summary and the indexes. Its channels, schemas and per-channel message
counts must equal what the Python ``mcap`` reader finds. The npm packages
(pinned in tests/ts_reader/package-lock.json) are installed by ``make test``
or, when missing, by ``npm ci`` here; without node/npm the test is skipped.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

pytestmark = [pytest.mark.world, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
TS_DIR = REPO / "tests" / "ts_reader"


def _npm_ready() -> None:
    """node and the pinned packages, installed with ``npm ci`` if missing."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("needs node and npm (the TypeScript reader's runtime): install Node.js 20 to run it")
    if not (TS_DIR / "node_modules" / "@mcap" / "core" / "package.json").exists():
        done = subprocess.run(
            ["npm", "ci", "--no-audit", "--no-fund"], cwd=TS_DIR, capture_output=True, text=True, timeout=600
        )
        assert done.returncode == 0, f"npm ci in {TS_DIR} failed:\n{done.stdout}\n{done.stderr}"


@pytest.fixture(scope="module")
def real_log(tmp_path_factory) -> Path:
    """The log of one whole delivery mission run by the CLI (seed 0)."""
    log = tmp_path_factory.mktemp("ts") / "log.mcap"
    done = subprocess.run(
        [sys.executable, "-m", "reparto.framework.cli", "run", "deliver_parcel", "--log", str(log)]
        + ["--no-report", "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return log


def python_view(path: Path) -> dict:
    """Channels (topic -> encoding, schema, count) as the Python mcap reader sees them."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = Counter(channel.topic for _schema, channel, _msg in reader.iter_messages())
    assert summary is not None
    channels = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        channels[ch.topic] = {
            "message_encoding": ch.message_encoding,
            "schema": schema.name if schema else None,
            "schema_encoding": schema.encoding if schema else None,
            "messages": counts.get(ch.topic, 0),
        }
    return {"channels": channels, "messages": sum(counts.values()), "statistics": summary.statistics.message_count}


def test_typescript_mcap_reader_sees_the_channels_schemas_and_messages_python_sees(real_log):
    _npm_ready()
    done = subprocess.run(
        ["node", str(TS_DIR / "read_mcap.mjs"), str(real_log)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    ts = json.loads(done.stdout)
    py = python_view(real_log)
    assert py["messages"] == py["statistics"] > 0
    for view in ("stream", "indexed"):
        assert ts[view]["channels"] == py["channels"], view
        assert ts[view]["messages"] == py["messages"], view
    assert ts["indexed"]["statistics_messages"] == py["messages"]
    assert ts["indexed"]["chunks"] > 1
    # the run's facts and its outcome reached the TypeScript reader too
    assert {"reparto.run", "reparto.outcome", "reparto.tick_index"} <= set(ts["stream"]["metadata"])
    # a real run: the camera, the scan and the tree all wrote messages
    for topic in ("/camera/wrist", "/scan", "/tree/ticks", "/tf"):
        assert py["channels"][topic]["messages"] > 0, topic
