"""Telemetry poses read from the world when looked at (:class:`LazyPoses`)."""

from __future__ import annotations

import numpy as np
import pytest
from reparto.framework.ticks import LazyPoses


def test_poses_are_read_once_when_first_looked_at():
    reads = []

    def read():
        reads.append(1)
        return {"arm_base": np.eye(4), "parcel_7": 2 * np.eye(4)}

    poses = LazyPoses(read, lambda: True)
    assert reads == []  # nobody looked: the world was not asked
    assert list(poses) == ["arm_base", "parcel_7"] and len(poses) == 2 and bool(poses)
    np.testing.assert_array_equal(dict(poses)["parcel_7"], 2 * np.eye(4))
    assert [k for k, _ in poses.items()] == ["arm_base", "parcel_7"] and len(list(poses.values())) == 2
    assert reads == [1]
    assert poses.read() is poses.read() and list(poses.read()) == ["arm_base", "parcel_7"]  # the dict, not read again
    assert reads == [1]


def test_poses_looked_at_after_the_world_stepped_raise_instead_of_being_the_next_steps():
    step = [0]
    poses = LazyPoses(lambda: {"a": np.eye(4)}, lambda n=step[0]: step[0] == n)
    step[0] += 1
    with pytest.raises(RuntimeError, match="after the world stepped"):
        poses["a"]
    with pytest.raises(RuntimeError, match="after the world stepped"):
        poses.read()
    read_in_time = LazyPoses(lambda: {"a": np.eye(4)}, lambda n=step[0]: step[0] == n)
    assert "a" in read_in_time
    step[0] += 1
    assert "a" in read_in_time  # read in time: kept
