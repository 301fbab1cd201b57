"""Fixtures for the SAPIEN world tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from reparto.framework.scene import load_scene

OFFICE_PATH = Path(__file__).resolve().parents[2] / "scenes" / "office.yaml"


@pytest.fixture(scope="session")
def office():
    return load_scene(OFFICE_PATH)
