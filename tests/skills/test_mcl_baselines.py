"""The MCL benchmark's baselines (bench/_mcl_baselines.py) compute what the
thesis' filter computes, so that the speedup is against the same work."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from reparto.framework.world import Pose2D
from reparto.skills.lib import mcl

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
import _mcl_baselines as bl  # noqa: E402
from test_mcl import ANGLES, asymmetric_map  # noqa: E402

MAX_R = 5.0


def _poses(m, n, seed):
    free = mcl.free_cells_world(m, 0.2)
    rng = np.random.default_rng(seed)
    xy = free[rng.integers(len(free), size=n)]
    return np.column_stack([xy, rng.uniform(-math.pi, math.pi, n)])


def test_the_ray_casters_agree_with_the_scan_simulator():
    m = asymmetric_map()
    poses = _poses(m, 12, 0)
    angles = ANGLES[::8]
    sim = np.array([mcl.simulate_scan(m, Pose2D(*p), angles, MAX_R) for p in poses])
    sim = np.where(np.isfinite(sim), sim, MAX_R)
    vec = bl.expected_ranges_numpy(m, poses, angles, MAX_R)
    np.testing.assert_allclose(vec, sim, atol=1e-9)  # the same quarter-cell march
    grid = m.occupied.tolist()
    dda = np.array(
        [
            [
                bl.cast_dda(grid, m.origin.x, m.origin.y, m.resolution_m, x, y, math.cos(t + a), math.sin(t + a), MAX_R)
                for a in angles
            ]
            for x, y, t in poses
        ]
    )
    # exact traversal: never past the marcher's hit, and within one march step of it
    step = 0.25 * m.resolution_m
    assert np.all(dda <= sim + 1e-9) and np.all(sim - dda <= step + 1e-9)


@pytest.mark.parametrize("name", sorted(bl.BASELINES))
def test_each_baseline_is_a_filter_step_that_finds_the_true_pose(name):
    m = asymmetric_map()
    rng = np.random.default_rng(0)
    truth = Pose2D(0.0, 2.0, 1.0)
    r = mcl.simulate_scan(m, truth, ANGLES[::40], MAX_R)
    parts = np.array([[0.0, 2.0, 1.0]] * 5 + [[3.0, -3.0, 0.0]] * 5)
    out = bl.BASELINES[name](m, parts, r, ANGLES[::40], MAX_R, 0.1, np.zeros(3), rng)
    assert out.shape == parts.shape
    assert (np.hypot(out[:, 0] - 0.0, out[:, 1] - 2.0) < 0.2).mean() > 0.9
