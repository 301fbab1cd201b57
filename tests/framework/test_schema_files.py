"""The committed JSON Schemas (docs/*.schema.json) are what `reparto schema`
generates, and the shipped missions and scenes point at them and pass."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml
from reparto.framework.registry import Registry
from reparto.framework.scene import SCENE_KEYS
from reparto.framework.schema import mission_schema, scene_schema

jsonschema = pytest.importorskip("jsonschema")

REPO = Path(__file__).resolve().parents[2]
MODELINE = re.compile(r"^# yaml-language-server: \$schema=(\S+)$")


def committed(name: str) -> str:
    return (REPO / "docs" / name).read_text(encoding="utf-8")


def test_committed_mission_schema_is_current():
    fresh = json.dumps(mission_schema(Registry.discover()), indent=2) + "\n"
    assert committed("mission.schema.json") == fresh, (
        "docs/mission.schema.json is stale: run 'reparto schema -o docs/mission.schema.json'"
    )


def test_committed_scene_schema_is_current():
    fresh = json.dumps(scene_schema(), indent=2) + "\n"
    assert committed("scene.schema.json") == fresh, (
        "docs/scene.schema.json is stale: run 'reparto schema --scene -o docs/scene.schema.json'"
    )


def test_scene_schema_covers_exactly_the_loader_keys():
    assert set(scene_schema()["properties"]) == SCENE_KEYS


@pytest.mark.parametrize(
    "path",
    sorted((REPO / "missions").glob("*.yaml")) + sorted((REPO / "scenes").glob("*.yaml")),
    ids=lambda p: f"{p.parent.name}/{p.name}",
)
def test_shipped_files_point_at_their_schema_and_pass_it(path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    m = MODELINE.match(first)
    assert m, f"{path.name}: first line should be the yaml-language-server modeline"
    schema_file = (path.parent / m.group(1)).resolve()
    assert schema_file.is_file(), schema_file
    validator = jsonschema.Draft202012Validator(json.loads(schema_file.read_text()))
    errors = [e.message for e in validator.iter_errors(yaml.safe_load(path.read_text()))]
    assert errors == []


@pytest.mark.parametrize(
    "bad",
    [
        {"scene": "x", "floor": {"size": [0.5, 8]}},
        {"scene": "x", "tables": {"t": {"center": [1, 1], "size": [0.8, 0.5], "height_m": 0.2, "approach_from": "up"}}},
        {"scene": "x", "parcels": [{"id": 50, "table": "t"}]},
        {"scene": "x", "events": [{"at_s": 1.0, "kidnap": [1, 2, 3], "remove_obstacle": "crate"}]},
        {"scene": "x", "wals": {}},
        {"description": "no name and no extends"},
    ],
)
def test_scene_schema_rejects(bad):
    validator = jsonschema.Draft202012Validator(scene_schema())
    assert list(validator.iter_errors(bad)), bad
