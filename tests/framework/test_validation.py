"""Every kind of bad mission gets its located error; good ones pass."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from reparto.framework.errors import InputError
from reparto.framework.registry import Registry, installed
from reparto.framework.scene import load_scene_checked
from reparto.framework.validate import load_and_check

BAD = Path(__file__).parent / "bad_missions"
BAD_SCENES = Path(__file__).parent / "bad_scenes"
SCENE_CASES = {"unknown_scene.yaml", "unknown_location.yaml", "unknown_marker.yaml"}


def expectations(path: Path) -> list[str]:
    return [m.group(1).strip() for m in re.finditer(r"^# expect: (.*)$", path.read_text(), re.M)]


@pytest.fixture
def all_skills(registry) -> Registry:
    """The test skills and the built-in ones (some corpus cases use both)."""
    out = registry.copy()
    builtin = installed()
    for name in builtin.names():
        out.register(builtin.get(name))
    return out


def assert_expected(path: Path, diagnostics) -> None:
    lines = [str(d) for d in diagnostics]
    for expected in expectations(path):
        loc, _, text = expected.partition(" ") if re.match(r"\d+:\d+ ", expected) else ("", "", expected)
        prefix = f"{path}:{loc}: error: " if loc else ""
        assert any(line.startswith(prefix) and text in line for line in lines), (expected, lines)


@pytest.mark.parametrize("path", sorted(BAD.glob("*.yaml")), ids=lambda p: p.stem)
def test_bad_mission_is_reported_where_it_is_wrong(path: Path, all_skills, monkeypatch):
    monkeypatch.chdir(Path(__file__).parents[2])  # scenes/ of the repository
    with pytest.raises(InputError) as info:
        load_and_check(path, all_skills)
    assert_expected(path, info.value.diagnostics)


@pytest.mark.parametrize("path", sorted(BAD_SCENES.glob("*.yaml")), ids=lambda p: p.stem)
def test_bad_scene_is_reported_where_it_is_wrong(path: Path):
    with pytest.raises(InputError) as info:
        load_scene_checked(path)
    assert_expected(path, info.value.diagnostics)


def test_shape_errors_do_not_hide_the_other_errors(registry):
    with pytest.raises(InputError) as info:
        load_and_check(BAD / "shape_error_hides_nothing.yaml", registry)
    assert len(info.value.diagnostics) == 4


def test_corpus_covers_every_expectation():
    files = list(BAD.glob("*.yaml"))
    assert len(files) >= 25
    assert all(expectations(p) for p in files)
    scenes = list(BAD_SCENES.glob("*.yaml"))
    assert len(scenes) >= 10 and all(expectations(p) for p in scenes)


def test_python_tag_never_executes(registry, tmp_path):
    marker = Path("/tmp/reparto-pwned")
    marker.unlink(missing_ok=True)
    with pytest.raises(InputError):
        load_and_check(BAD / "python_tag.yaml", registry)
    assert not marker.exists()


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", "empty file"),
        (b"   \n\n", "empty file"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary file"),
        (b"mission: caf\xe9\n", "not UTF-8"),
        (b"--- {mission: a, tree: {succeed: {}}}\n--- {mission: b}\n", "another document"),
    ],
)
def test_unreadable_files(tmp_path, registry, content, message):
    path = tmp_path / "m.yaml"
    path.write_bytes(content)
    with pytest.raises(InputError) as info:
        load_and_check(path, registry)
    assert str(info.value).startswith(f"{path}:") and message in str(info.value)


def test_missing_file_and_directory(tmp_path, registry):
    for path, message in ((tmp_path / "nope.yaml", "no such file"), (tmp_path, "is a directory")):
        with pytest.raises(InputError) as info:
            load_and_check(path, registry)
        assert f"{path}:1:1: error: {message}" in str(info.value)


def test_set_override_of_unknown_key(registry):
    good = Path(__file__).parent / "good_missions" / "wave_twice.yaml"
    with pytest.raises(InputError) as info:
        load_and_check(good, registry, {"tmes": 3})
    assert "--set:1:1: error: 'tmes' is not a blackboard key" in str(info.value)
    assert "did you mean 'times'" in str(info.value)


def test_set_override_is_type_checked(registry):
    good = Path(__file__).parent / "good_missions" / "wave_twice.yaml"
    with pytest.raises(InputError) as info:
        load_and_check(good, registry, {"times": 99})
    assert "must be <= 10, got 99 (from ${times})" in str(info.value)
    assert load_and_check(good, registry, {"times": 3}).blackboard["times"] == 3


def test_set_values_are_checked_against_the_scene(monkeypatch):
    repo = Path(__file__).parents[2]
    monkeypatch.chdir(repo)
    with pytest.raises(InputError) as info:
        load_and_check(repo / "missions" / "deliver_parcel.yaml", overrides={"dropoff": "table_Q", "parcle": 3})
    text = str(info.value)
    assert "--set:1:1: error: 'parcle' is not a blackboard key" in text
    assert "scene 'office' has no table 'table_Q' (from ${dropoff}) (did you mean 'table_D'?)" in text
    assert "has no location 'table_Q' (from ${dropoff})" in text
