"""``reparto map build`` writes only where the user named, or the scene's
own map, or beside the scene under its own name: never over another file."""

from __future__ import annotations

import yaml
from reparto.framework.cli import main
from reparto.framework.scene import load_scene

OFFICE = load_scene("office").path


def _variant(tmp_path, name, extra=""):
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        f"scene: {name}\nextends: {OFFICE}\n{extra}"
        "obstacles:\n  - {name: crate, center: [5.0, 3.75], size: [0.4, 0.4, 0.5]}\n"
    )
    return path


def test_a_variant_never_overwrites_its_bases_map_and_a_foreign_map_path_is_left_alone(tmp_path, capsys):
    base_map = load_scene("office").map_path
    before = (base_map.read_bytes(), base_map.with_suffix(".png").read_bytes())
    variant = _variant(tmp_path, "variant")
    assert load_scene(str(variant)).map_path == base_map  # it inherits the base's map
    assert main(["map", "build", str(variant)]) == 0
    assert main(["map", "build", str(variant)]) == 0  # its own map is rebuilt in place
    assert (base_map.read_bytes(), base_map.with_suffix(".png").read_bytes()) == before
    own = tmp_path / "variant.map.yaml"
    assert yaml.safe_load(own.read_text())["built_from"] == "variant" and own.with_suffix(".png").is_file()
    assert "not scene 'variant''s own" in capsys.readouterr().err

    victim = tmp_path / "notes.txt"
    victim.write_text("not a map")
    pointing = _variant(tmp_path, "pointing", "map: notes.txt\n")
    assert main(["map", "build", str(pointing)]) == 0
    assert victim.read_text() == "not a map" and (tmp_path / "pointing.map.yaml").is_file()


def test_when_no_default_is_free_it_refuses_and_o_writes_where_named(tmp_path, capsys):
    taken = tmp_path / "taken.map.yaml"
    taken.write_text("somebody else's file\n")
    scene = _variant(tmp_path, "taken")
    assert main(["map", "build", str(scene)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{taken}:1:1: error: not overwriting") and "-o PATH" in err
    assert taken.read_text() == "somebody else's file\n"
    named = tmp_path / "out" / "mine.yaml"
    assert main(["map", "build", str(scene), "-o", str(named)]) == 0
    assert named.is_file() and named.with_suffix(".png").is_file()
