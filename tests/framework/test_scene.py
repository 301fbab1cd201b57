"""Scene loading: the office, variants, and located errors for bad files."""

import math
import textwrap
from pathlib import Path

import pytest
from reparto.framework.errors import InputError
from reparto.framework.scene import load_scene

ROOT = Path(__file__).resolve().parents[2]
OFFICE = ROOT / "scenes" / "office.yaml"


def test_office_has_the_contract():
    s = load_scene(OFFICE)
    assert s.name == "office"
    assert set(s.tables) == {"table_A", "table_B", "table_C", "table_D"}
    assert {"home", "table_A", "table_B", "table_C", "table_D"} <= set(s.locations)
    assert s.marker_ids == {7, 12}
    assert s.parcels[7].table == "table_A" and s.parcels[12].table == "table_B"
    assert s.map_path == (ROOT / "maps" / "office.yaml").resolve()
    fx, fy = s.floor_size_xy_m
    assert 9.0 <= fx <= 11.0 and 7.0 <= fy <= 9.0


def test_parcels_lie_on_their_tables_inside_the_place_region():
    s = load_scene(OFFICE)
    for p in s.parcels.values():
        t = s.tables[p.table]
        (cx, cy), (sx, sy) = t.place_center_xy_m, t.place_size_xy_m
        assert abs(p.center_xyz_m[0] - cx) <= sx / 2 and abs(p.center_xyz_m[1] - cy) <= sy / 2
        assert p.center_xyz_m[2] == pytest.approx(t.height_m + p.size_m / 2)


def test_approach_pose_faces_its_table():
    s = load_scene(OFFICE)
    for t in s.tables.values():
        a = t.approach
        to_table = math.atan2(t.center_xy_m[1] - a.y, t.center_xy_m[0] - a.x)
        assert math.cos(to_table - a.yaw) == pytest.approx(1.0, abs=1e-9)


def write(tmp_path, text, name="bad.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def errors_of(path):
    with pytest.raises(InputError) as exc:
        load_scene(path)
    return str(exc.value)


def test_unknown_key_is_located(tmp_path):
    p = write(
        tmp_path,
        """\
        scene: x
        floor: {size: [5, 5]}
        tabels: {}
        """,
    )
    msg = errors_of(p)
    assert msg.startswith(f"{p}:3:1: error: unknown scene key 'tabels'")


def test_bad_values_give_one_line_each(tmp_path):
    p = write(
        tmp_path,
        """\
        scene: x
        floor: {size: [5, 5]}
        tables:
          t1: {center: [1, 1], size: [0.8, 0.5], height_m: 2.0, approach_from: north}
          t2: {center: [3, 1], size: [0.8, 0.5], height_m: 0.2, approach_from: up}
        locations:
          home: [1, 3]
        parcels:
          - {id: 99, table: t1}
          - {id: 3, table: nowhere}
        """,
    )
    lines = errors_of(p).splitlines()
    assert any(line.startswith(f"{p}:4:") and "height_m = 2.0 is out of range" in line for line in lines)
    assert any(line.startswith(f"{p}:5:") and "approach_from must be one of" in line for line in lines)
    assert any(line.startswith(f"{p}:7:9: error:") and "list of 3 numbers" in line for line in lines)
    assert any(line.startswith(f"{p}:9:") and "DICT_4X4_50 marker id" in line for line in lines)
    assert any(line.startswith(f"{p}:10:") and "unknown table 'nowhere'" in line for line in lines)
    assert all(": error: " in line for line in lines)


def test_yaml_syntax_error_is_located(tmp_path):
    p = write(tmp_path, "scene: x\nfloor: {size: [5, 5]\n")
    assert errors_of(p).startswith(f"{p}:")


def test_missing_file():
    assert "no such file" in errors_of("/nonexistent/scene.yaml")


def test_variant_extends_office_with_obstacles_and_events(tmp_path):
    p = write(
        tmp_path,
        f"""\
        scene: office_blocked
        extends: {OFFICE}
        obstacles:
          - {{name: box1, center: [5.0, 4.0], size: [0.4, 0.4, 0.5]}}
        events:
          - {{at_s: 12.5, kidnap: [5.0, 1.5, 90]}}
          - {{at_s: 3.0, remove_obstacle: box1}}
          - {{at_s: 4.0, add_obstacle: {{name: box2, center: [3, 4], size: [0.3, 0.3, 0.3]}}}}
        """,
        "variant.yaml",
    )
    s = load_scene(p)
    base = load_scene(OFFICE)
    assert s.name == "office_blocked" and set(s.tables) == set(base.tables)
    assert s.map_path == base.map_path  # the map does not know the box
    assert [o.name for o in s.obstacles] == ["box1"]
    assert [e.kind for e in s.events] == ["remove_obstacle", "add_obstacle", "kidnap"]
    kid = s.events[-1]
    assert kid.pose.yaw == pytest.approx(math.pi / 2) and kid.source.startswith(f"{p}:")


def test_remove_of_unknown_obstacle_is_an_error(tmp_path):
    p = write(
        tmp_path,
        f"""\
        scene: v
        extends: {OFFICE}
        events:
          - {{at_s: 1, remove_obstacle: ghost}}
        """,
    )
    assert f"{p}:4:" in errors_of(p) and "no obstacle named 'ghost'" in errors_of(p)


def test_committed_robot_and_marker_assets_are_the_generators_output():
    import cv2
    import numpy as np
    from reparto.framework.sim import markers
    from reparto.framework.sim.urdf import URDF_PATH, youbot_urdf

    assert URDF_PATH.read_text() == youbot_urdf()
    assert markers.CUBE_OBJ.read_text() == markers.cube_obj_text()
    for mid in (7, 12):
        img = cv2.imread(str(markers.texture_path(mid)), cv2.IMREAD_UNCHANGED)
        assert img.ndim == 3 and img.shape[2] == 3  # RGB: SAPIEN renders grayscale textures as nothing
        np.testing.assert_array_equal(img[:, :, ::-1], markers.marker_texture(mid, markers.DEFAULT_FILL))
        d = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
        _, ids, _ = d.detectMarkers(img)
        assert ids is not None and ids.ravel().tolist() == [mid]


def test_the_scene_takes_its_robots_geometry_from_the_description_it_names(tmp_path):
    from reparto.framework.robot import load_robot
    from reparto.framework.sim import youbot as yb

    s = load_scene(OFFICE)
    assert s.robot == load_robot("youbot") == yb.DESCRIPTION  # one description: the scene's and the simulator's
    t = s.tables["table_A"]  # served from the north, at the default gap of 0.03 m
    north_edge_y = t.center_xy_m[1] + t.size_xy_m[1] / 2
    assert t.approach_from == "north"
    assert math.isclose(t.approach.y - north_edge_y, s.robot.front_m + 0.03, abs_tol=1e-9)  # the bumper 3 cm off
    bad = tmp_path / "bad.yaml"
    bad.write_text("scene: bad\nextends: office\nrobot: r2d2\n")
    with pytest.raises(InputError) as e:
        load_scene(bad)
    assert "bad.yaml:3:8: error: unknown robot 'r2d2'" in str(e.value)


def test_pose_problem_answers_from_the_geometry():
    from reparto.framework.world import Pose2D

    s = load_scene(ROOT / "scenes" / "office_blocked.yaml")
    assert s.pose_problem(s.locations["home"]) is None
    for name in s.tables:
        assert s.pose_problem(s.locations[name], obstacles=False) is None
    assert "off the floor" in s.pose_problem(Pose2D(-1.0, 4.0, 0.0))
    assert "not a finite pose" in s.pose_problem(Pose2D(math.nan, 4.0, 0.0))
    assert "wall" in s.pose_problem(Pose2D(5.0, 3.42, 0.0))
    assert "obstacle 'crate'" in s.pose_problem(Pose2D(5.0, 3.9, 0.0))
    assert s.pose_problem(Pose2D(5.0, 3.9, 0.0), obstacles=False) is None
