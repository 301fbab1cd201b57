"""Shared subtree files: ``include: [path, ...]`` brings in other files'
``subtrees:``; errors point into the file they are in."""

from __future__ import annotations

from pathlib import Path

import pytest
from reparto.framework.errors import InputError
from reparto.framework.mission import load_mission
from reparto.framework.resources import missions_dir
from reparto.framework.testing import run_tree
from reparto.framework.validate import load_and_check

BAD = Path("tests/framework/bad_missions")
REPO = Path(__file__).parents[2]


@pytest.fixture(autouse=True)
def _at_repo(monkeypatch):
    monkeypatch.chdir(REPO)


def diagnostics(path, registry) -> list[str]:
    with pytest.raises(InputError) as info:
        load_and_check(path, registry)
    return [str(d) for d in info.value.diagnostics]


def test_an_error_inside_an_included_file_points_at_that_file(registry):
    lines = diagnostics(BAD / "include_error_inside.yaml", registry)
    assert lines == [f"{BAD}/included/broken.yaml:4:12: error: unknown skill 'wav' (did you mean 'wave'?)"]


def test_a_cycle_is_reported_at_the_including_line(registry):
    lines = diagnostics(BAD / "include_cycle.yaml", registry)
    assert any(line.startswith(f"{BAD}/included/back.yaml:1:11: error: include cycle: ") for line in lines), lines


def test_a_file_included_twice_is_read_once(registry, tmp_path):
    (tmp_path / "lib.yaml").write_text("subtrees:\n  w: {tree: {wave: {times: 1}}}\n")
    (tmp_path / "a.yaml").write_text("include: [lib.yaml]\n")
    (tmp_path / "m.yaml").write_text("mission: m\ninclude: [a.yaml, lib.yaml]\ntree: {subtree: w}\n")
    trace = run_tree(tmp_path / "m.yaml", registry=registry, default=None)
    assert trace.result == "SUCCESS"
    assert set(load_mission(tmp_path / "m.yaml").included) == {str(tmp_path / "a.yaml"), str(tmp_path / "lib.yaml")}


def test_nodes_of_an_included_subtree_name_their_file(registry, tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "waves.yaml").write_text("subtrees:\n  w:\n    tree: {wave: {times: 1}}\n")
    (tmp_path / "m.yaml").write_text(
        "mission: m\ninclude: [lib/waves.yaml]\ntree: {sequence: {children: [{subtree: w}]}}\n"
    )
    trace = run_tree(tmp_path / "m.yaml", registry=registry, default=None)
    sources = {n.kind: n.source for n in trace.nodes}
    assert sources["wave"] == f"{tmp_path}/lib/waves.yaml:3:12"
    assert sources["sequence"] == f"{tmp_path}/m.yaml:3:8"


DELIVERIES = [
    "deliver_blocked_corridor",
    "deliver_kidnapped",
    "deliver_known_start",
    "deliver_parcel",
    "deliver_two_parcels",
]


@pytest.mark.parametrize("name", DELIVERIES)
def test_every_delivery_uses_the_shared_go_to_and_recovery(name):
    mission = load_and_check(missions_dir() / f"{name}.yaml", check_scene=False)
    shared = str(missions_dir() / "shared" / "navigation.yaml")
    assert mission.subtrees["go_to"].path == shared and mission.subtrees["recover"].path == shared
    assert "go_to:" not in mission.text
