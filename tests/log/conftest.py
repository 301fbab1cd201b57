"""Shared fixtures: the scripted delivery (bench/_scripted_delivery.py), run by the real runner, recorded into a log."""

from __future__ import annotations

import pytest
from _scripted_delivery import record_delivery as record_mission


@pytest.fixture(scope="session")
def mission_log(tmp_path_factory):
    """A finished log of the default scripted delivery (with a few camera frames)."""
    path = tmp_path_factory.mktemp("log") / "log.mcap"
    nodes, records = record_mission(path, frames=True)
    return path, nodes, records


@pytest.fixture(scope="session")
def failed_log(tmp_path_factory):
    """A finished log of a mission whose last place fails."""
    path = tmp_path_factory.mktemp("failed") / "log.mcap"
    nodes, records = record_mission(path, parcels=2, drive_ticks=40, fail_last_place=True)
    return path, nodes, records
