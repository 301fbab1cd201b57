"""Maps: rasterization, the ROS map_server round trip, the committed map."""

from pathlib import Path

import numpy as np
import yaml
from reparto.framework.mapfile import load_map, map_image, save_map
from reparto.framework.maps import build_map, rasterize_boxes
from reparto.framework.scene import Box, load_scene
from reparto.framework.world import Pose2D

ROOT = Path(__file__).resolve().parents[2]
OFFICE = ROOT / "scenes" / "office.yaml"


def test_rasterize_one_box_exactly():
    box = Box("b", (1.0, 1.0), (0.5, 0.3, 1.0))
    occ = rasterize_boxes([box], (40, 40), Pose2D(0, 0, 0), 0.05, height_m=0.04)
    assert occ.sum() == 10 * 6  # 0.5 / 0.05 by 0.3 / 0.05 cells
    rows, cols = np.nonzero(occ)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (17, 22, 15, 24)


def test_boxes_above_the_laser_plane_are_not_in_the_map():
    high = Box("shelf", (1.0, 1.0), (0.5, 0.5, 0.2), base_z_m=0.5)
    assert not rasterize_boxes([high], (40, 40), Pose2D(0, 0, 0), 0.05, height_m=0.04).any()


def test_round_trip(tmp_path):
    m = build_map(load_scene(OFFICE))
    png, yml = save_map(m, tmp_path / "office.yaml")
    meta = yaml.safe_load(yml.read_text())
    assert meta["resolution"] == 0.05 and meta["image"] == "office.png" and len(meta["origin"]) == 3
    back = load_map(yml)
    np.testing.assert_array_equal(back.occupied, m.occupied)
    np.testing.assert_array_equal(back.unknown, m.unknown)
    assert back.origin == m.origin


def test_committed_map_equals_a_fresh_build():
    scene = load_scene(OFFICE)
    fresh = build_map(scene)
    committed = load_map(scene.map_path)
    np.testing.assert_array_equal(map_image(committed), map_image(fresh))
    assert committed.origin == fresh.origin and committed.resolution_m == fresh.resolution_m


def test_map_knows_walls_and_tables_and_home_is_free():
    scene = load_scene(OFFICE)
    m = build_map(scene)
    for name in ("home", "table_A", "table_B", "table_C", "table_D"):
        p = scene.locations[name]
        r, c = m.world_to_cell(p.x, p.y)
        assert not m.occupied[r, c] and not m.unknown[r, c], name
    for x, y in [(5.0, 0.0), (0.0, 4.0), (1.2, 1.0), (5.0, 3.4)]:  # walls, table_A centre
        r, c = m.world_to_cell(x, y)
        assert m.occupied[r, c], (x, y)
    r, c = m.world_to_cell(-0.2, -0.2)  # outside the building
    assert m.unknown[r, c]


def test_map_build_command_writes_the_pair(tmp_path, capsys):
    import argparse

    from reparto.framework.commands import map as map_cmd

    args = argparse.Namespace(scene=str(OFFICE), output=str(tmp_path / "o.yaml"), resolution=0.05)
    assert map_cmd.run(args) == 0
    assert (tmp_path / "o.png").exists() and "210x170 cells" in capsys.readouterr().out
    np.testing.assert_array_equal(load_map(tmp_path / "o.yaml").occupied, build_map(load_scene(OFFICE)).occupied)


def test_map_cells_are_capped():
    import pytest
    from reparto.framework.errors import InputError
    from reparto.framework.maps import MAX_MAP_CELLS

    scene = load_scene(Path(__file__).resolve().parents[2] / "scenes" / "office.yaml")
    with pytest.raises(InputError, match=f"more than {MAX_MAP_CELLS:,} cells"):
        build_map(scene, resolution_m=0.004)
