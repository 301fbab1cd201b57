"""What the mission process sends the log process comes back equal, and so does a summary."""

from __future__ import annotations

import pickle

import numpy as np
from reparto.framework.log import wire
from reparto.framework.log.selection import LoggedTick, subsample
from reparto.framework.log.values import Summary, _array_to_json, compact
from reparto.framework.ticks import LogMessage, NodeTick
from reparto.framework.world import JointStates, LaserScan, Pose2D


def _equal(a, b) -> bool:
    if isinstance(a, np.ndarray):
        same = a.dtype == b.dtype and a.shape == b.shape
        nan = a.dtype.kind in "fc"
        return same and (np.array_equal(a, b, equal_nan=nan) if a.dtype.kind != "O" else a.tolist() == b.tolist())
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, Summary):
        return isinstance(b, Summary) and a.json == b.json
    if hasattr(a, "__dataclass_fields__"):
        return type(a) is type(b) and all(_equal(getattr(a, f), getattr(b, f)) for f in a.__dataclass_fields__)
    return type(a) is type(b) and (a == b or (a != a and b != b))


def test_a_selected_tick_comes_back_equal_field_by_field():
    rng = np.random.default_rng(0)
    lt = LoggedTick(
        7,
        0.35,
        "RUNNING",
        (NodeTick(0, "RUNNING", ""), NodeTick(3, "SUCCESS", "done")),
        writes={"pose": Pose2D(np.float64(1.5), 2.0, -0.5), "cov": np.eye(3), "p": compact(rng.normal(size=(500, 3)))},
        messages=(LogMessage("WARNING", "log", "x"),),
        pose_est=Pose2D(np.float64(1.0), np.float64(2.0), np.float64(0.1)),
        scan=LaserScan(0.3, -2.0, 0.01, 0.05, 5.6, np.array([1.0, np.inf, 2.5]), Pose2D(0.2, 0.0, 0.0)),
        joints=JointStates(0.35, ("a", "b"), np.array([0.1, 0.2], np.float32), np.zeros(2, np.float32), 0.03),
        particles=rng.normal(size=(200, 3)),
        tf_input=(None, Pose2D(0, 0, 0), ("arm_base",), (), np.eye(4)[None], None),
        pose_error=(0.01, 0.002),
    )
    back = pickle.loads(wire.dumps(("ticks", [lt])))
    assert back[0] == "ticks" and _equal(back[1][0], lt)
    assert type(back[1][0].pose_est.x) is np.float64 and back[1][0].joints.positions.dtype == np.float32


def test_arrays_of_every_kind_come_back_equal():
    values = [
        np.arange(12, dtype=np.int32).reshape(3, 4),
        np.arange(12.0).reshape(3, 4).T,  # not contiguous
        np.array([1.0, 2.0], dtype=">f8"),  # big-endian: numpy's own reduction
        np.array(["a", "bc"]),
        np.array([{"k": 1}, None], dtype=object),
        np.zeros((0, 3)),
        np.array([1 + 2j]),
        np.float32(0.1),
        np.float64(np.nan),
    ]
    for v in values:
        assert _equal(pickle.loads(wire.dumps(v)), v), v


def test_an_array_summary_counts_only_finite_values():
    a = np.arange(300.0).reshape(100, 3)
    assert _array_to_json(a)["min"] == 0.0 and _array_to_json(a)["max"] == 299.0
    assert _array_to_json(a)["mean"] == float(a.mean())
    a[5, 1], a[7, 2], a[0, 0] = np.inf, np.nan, -np.inf
    finite = a[np.isfinite(a)]
    got = _array_to_json(a)
    assert (got["min"], got["max"], got["mean"]) == (float(finite.min()), float(finite.max()), float(finite.mean()))
    assert "min" not in _array_to_json(np.full((10, 10), np.nan))


def test_a_float64_summary_is_numpys_min_max_and_mean_to_the_bit():
    """The summary of a plain float64 array calls the reductions without
    numpy's wrappers; what it gives must be min(), max() and mean() exactly
    (the log's bytes do not change), and anything else takes numpy's way."""
    rng = np.random.default_rng(3)
    for size in (65, 66, 127, 999, 2000 * 3, 12345):
        for scale in (1e-3, 1.0, 1e7, 1e306):
            a = rng.normal(5.0, 3.0, size) * scale
            for arr in (a, a.reshape(-1, 3) if size % 3 == 0 else a[None]):
                with np.errstate(over="ignore"):  # the 1e306 arrays' sums overflow: their mean is inf
                    got, mean = _array_to_json(arr), float(arr.mean())
                assert (got["min"], got["max"]) == (float(arr.min()), float(arr.max()))
                assert got["mean"] == (mean if np.isfinite(mean) else {"__type__": "float", "value": repr(mean)})
    strided = rng.normal(size=(300, 4))[:, ::2]  # not contiguous: numpy's own reductions
    assert _array_to_json(strided)["mean"] == float(strided.mean())
    masked = np.ma.masked_greater(np.arange(300.0), 100.0)  # a subclass: its own min/max/mean
    assert _array_to_json(masked)["max"] == float(masked.max()) == 100.0
    assert _array_to_json(np.arange(300, dtype=np.float32))["dtype"] == "float32"


def test_a_float64_scalar_comes_back_with_its_bits_and_type():
    for x in (np.float64(0.1), np.float64(-0.0), np.float64(np.inf), np.float64(np.nan), np.float64(5e-324)):
        back = pickle.loads(wire.dumps(x))
        assert type(back) is np.float64 and back.tobytes() == x.tobytes()


def test_subsample_picks_the_same_evenly_spaced_rows_every_time():
    a = np.arange(2000 * 3.0).reshape(2000, 3)
    rows = np.linspace(0, 1999, 200).astype(int)
    for _ in range(2):  # the second call takes the rows it kept
        np.testing.assert_array_equal(subsample(a, 200), a[rows])
    assert subsample(a[:150], 200) is not None and len(subsample(a[:150], 200)) == 150
    np.testing.assert_array_equal(subsample(a[:999], 10), a[:999][np.linspace(0, 998, 10).astype(int)])
