"""`reparto init DIR`: the project it makes validates, its tree test passes,
its scene variant has its own map, and it never writes into a used folder."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
from reparto.framework.cli import main
from reparto.framework.mapfile import load_map
from reparto.framework.resources import maps_dir
from reparto.framework.scene import load_scene


def test_init_makes_a_project_whose_mission_validates_and_test_passes(tmp_path, capsys):
    project = tmp_path / "proj"
    assert main(["init", str(project)]) == 0
    capsys.readouterr()
    readme = (project / "README.md").read_text()
    assert len(readme.splitlines()) == 3
    assert main(["validate", str(project / "missions" / "my_delivery.yaml")]) == 0
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
        cwd=project,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert "3 passed" in res.stdout


def test_the_scene_variant_has_a_map_with_its_cabinet(tmp_path, capsys):
    project = tmp_path / "proj"
    assert main(["init", str(project)]) == 0
    scene = load_scene(project / "scenes" / "my_office.yaml")
    assert scene.map_path == (project / "maps" / "my_office.yaml").resolve()
    mine, office = load_map(scene.map_path), load_map(maps_dir() / "office.yaml")
    assert mine.occupied.shape == office.occupied.shape
    r, c = mine.world_to_cell(9.6, 6.0)
    assert mine.occupied[r, c] and not office.occupied[r, c]  # the cabinet, in this map only
    assert np.count_nonzero(mine.occupied & ~office.occupied) > 0
    assert not np.any(office.occupied & ~mine.occupied)  # the rest is the office


def test_init_refuses_a_folder_with_files(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["init", str(tmp_path)]) == 2
    assert "nothing written" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]
