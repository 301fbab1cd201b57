"""Inputs are read with limits: regular files only, capped in size and depth."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
from reparto.framework.errors import InputError
from reparto.framework.mission import MAX_TREE_DEPTH, parse_mission
from reparto.framework.scene import load_scene
from reparto.framework.validate import load_and_check
from reparto.framework.yamlsrc import MAX_DEPTH, MAX_FILE_BYTES, parse_yaml, read_bytes


def _refused(path, registry) -> str:
    with pytest.raises(InputError) as info:
        load_and_check(path, registry)
    return str(info.value)


def test_a_fifo_is_refused_not_waited_on(tmp_path, registry):
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    result: list[str] = []
    reader = threading.Thread(target=lambda: result.append(_refused(fifo, registry)), daemon=True)
    reader.start()
    reader.join(20)
    if reader.is_alive():  # unblock the reader before failing
        with open(fifo, "w"):
            pass
        reader.join(5)
    assert result and f"{fifo}:1:1: error: is a FIFO, expected a regular file" in result[0]


def test_a_device_is_refused(registry):
    assert "/dev/zero:1:1: error: is a device, expected a regular file" in _refused("/dev/zero", registry)


def test_a_scene_that_is_a_device_is_refused():
    with pytest.raises(InputError, match="is a device"):
        load_scene("/dev/zero")


@pytest.mark.parametrize("megabytes", [5, 50])
def test_an_oversized_mission_is_refused_before_parsing(tmp_path, registry, megabytes):
    path = tmp_path / "big.yaml"
    line = b"  k: [" + b"1, " * 40 + b"1]\n"
    with open(path, "wb") as f:
        f.write(b"mission: m\ntree: {succeed: {}}\nblackboard:\n")
        f.write(line * (megabytes * 1_000_000 // len(line)))
    text = _refused(path, registry)
    assert f"{path}:1:1: error: file is larger than {MAX_FILE_BYTES:,} bytes" in text


def test_read_bytes_reads_up_to_the_limit(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_bytes(b"x" * 100)
    assert read_bytes(path, limit=100) == b"x" * 100
    with pytest.raises(InputError, match="larger than 99 bytes"):
        read_bytes(path, limit=99)


def test_nesting_beyond_the_limit_is_located_not_a_recursion_error():
    deep = "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1)
    with pytest.raises(InputError) as info:
        parse_yaml(f"a:\n  {deep}\n", "f.yaml")
    assert str(info.value).startswith(f"f.yaml:2:{MAX_DEPTH + 2}: error: nested more than {MAX_DEPTH} levels deep")
    ok = "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1)
    assert parse_yaml(f"a: {ok}", "f.yaml")["a"] is not None


def test_a_tree_at_the_depth_limit_passes_and_one_deeper_does_not(registry):
    def mission(depth: int) -> str:
        return "mission: m\ntree: " + "{inverter: {child: " * (depth - 1) + "{succeed: {}}" + "}}" * (depth - 1)

    m = parse_mission(mission(MAX_TREE_DEPTH))
    from reparto.framework.validate import check_mission

    assert check_mission(m, registry) == []
    errors = check_mission(parse_mission(mission(MAX_TREE_DEPTH + 1)), registry)
    assert [e.message for e in errors] == [f"the tree is nested more than {MAX_TREE_DEPTH} nodes deep"]


def test_limits_are_documented():
    docs = (Path(__file__).parents[2] / "docs" / "missions.md").read_text()
    for limit in (f"{MAX_FILE_BYTES:,}", str(MAX_DEPTH), str(MAX_TREE_DEPTH)):
        assert limit in docs
