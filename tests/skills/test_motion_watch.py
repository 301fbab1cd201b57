"""Contact and stall detection from the laser (issue 10 §5: a base pushing
against a wall went unnoticed until the estimate was lost)."""

import math

import numpy as np
import pytest
from reparto.framework.world import OccupancyMap, Pose2D
from reparto.skills.lib import mcl
from reparto.skills.lib import motion_watch as mw

ANGLES = np.linspace(-math.radians(120), math.radians(120), 240)
LASER = Pose2D(0.30, 0.0, 0.0)


def room() -> OccupancyMap:
    """A 6 x 4 m room with a pillar and a doorway: scans that fix the pose."""
    occ = np.zeros((80, 120), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[30:40, 70:78] = True
    occ[55:80, 40] = True
    return OccupancyMap(occ, 0.05, Pose2D(0.0, 0.0, 0.0))


def corridor() -> OccupancyMap:
    """Two parallel walls 1.2 m apart, 40 m long: nothing along the axis
    within the laser's range."""
    occ = np.zeros((40, 800), bool)
    occ[8, :] = occ[32, :] = True
    return OccupancyMap(occ, 0.05, Pose2D(0.0, 0.0, 0.0))


def scan_base(m: OccupancyMap, pose: Pose2D, rng) -> np.ndarray:
    r = mcl.simulate_scan(m, pose.compose(LASER), ANGLES, 5.6) + rng.normal(0.0, 0.01, len(ANGLES))
    r[r >= 5.6] = np.inf
    return mw.scan_points_base(r, ANGLES, LASER, 0.02, 5.6)


def run_watch(m, truth_step: Pose2D, odom_step: Pose2D, start: Pose2D, steps=25, seed=0):
    """10 Hz scans; the true base moves by ``truth_step`` per scan, the
    odometry claims ``odom_step``. Returns the scan index where the watch
    first reports a stall (None: never)."""
    rng = np.random.default_rng(seed)
    watch = mw.StallWatch()
    truth, odom = start, Pose2D(0.0, 0.0, 0.0)
    for k in range(steps):
        if watch.update(0.1 * k, odom, scan_base(m, truth, rng)):
            return k
        truth, odom = truth.compose(truth_step), odom.compose(odom_step)
    return None


def test_scaled_motion_ends_at_the_motion_and_halves_compose():
    d = Pose2D(0.3, 0.1, 0.8)
    assert np.allclose(mw.scaled_motion(d, 1.0).as_array(), d.as_array())
    assert np.allclose(mw.scaled_motion(d, 0.0).as_array(), 0.0)
    half = mw.scaled_motion(d, 0.5)
    assert np.allclose(half.compose(half).as_array(), d.as_array())
    straight = Pose2D(0.4, -0.2, 0.0)
    assert np.allclose(mw.scaled_motion(straight, 0.25).as_array(), [0.1, -0.05, 0.0])


def test_contact_points_and_range_min():
    # one reading under the minimum range (touching the laser), one 5 cm ahead of the front face
    pts = mw.scan_points_base(np.array([0.02, 0.04, np.inf]), np.array([0.0, 0.0, 0.5]), LASER, 0.02, 5.6)
    assert len(pts) == 2 and np.allclose(pts[0], [0.30, 0.0])
    inside = mw.inside_footprint(pts, (0.58, 0.38), 0.02)
    assert inside.tolist() == [True, False]
    assert mw.inside_footprint(np.array([[0.0, 0.2], [0.0, 0.22]]), (0.58, 0.38), 0.02).tolist() == [True, False]


@pytest.mark.parametrize("step", [Pose2D(0.04, 0.0, 0.0), Pose2D(0.03, 0.01, 0.05), Pose2D(0.0, 0.0, 0.1)])
def test_moving_as_commanded_is_not_a_stall(step):
    assert run_watch(room(), step, step, Pose2D(1.5, 1.5, 0.2)) is None


@pytest.mark.parametrize("step", [Pose2D(0.04, 0.0, 0.0), Pose2D(0.03, 0.01, 0.05), Pose2D(0.0, 0.0, 0.1)])
def test_wheels_turning_while_the_base_stands_is_a_stall(step):
    k = run_watch(room(), Pose2D(0.0, 0.0, 0.0), step, Pose2D(1.5, 1.5, 0.2))
    assert k is not None and k <= 14  # the 1 s window, plus the checks in a row


def test_moving_at_a_quarter_of_the_odometry_is_a_stall():
    odom = Pose2D(0.04, 0.0, 0.0)
    assert run_watch(room(), Pose2D(0.01, 0.0, 0.0), odom, Pose2D(1.5, 1.5, 0.2)) is not None


def test_featureless_corridor_is_not_called_a_stall():
    # along the axis the scans look alike for any fraction: no evidence, no claim
    step = Pose2D(0.04, 0.0, 0.0)
    assert run_watch(corridor(), step, step, Pose2D(5.0, 1.0, 0.0)) is None


def test_kidnapped_base_is_not_called_a_stall():
    # the scan after the jump fits no fraction of the odometry's motion
    m = room()
    rng = np.random.default_rng(1)
    watch = mw.StallWatch()
    odom = Pose2D(0.0, 0.0, 0.0)
    step = Pose2D(0.04, 0.0, 0.0)
    for k in range(25):
        truth = (
            Pose2D(1.5 + 0.04 * k, 1.5, 0.0)
            if k < 10
            else Pose2D(4.5, 2.5, 2.0).compose(Pose2D(0.04 * (k - 10), 0.0, 0.0))
        )
        assert not watch.update(0.1 * k, odom, scan_base(m, truth, rng)), k
        odom = odom.compose(step)


def test_warm_up_loads_the_kernel_a_stall_check_calls():
    """In a fresh process: after warm_up(), a real stall check dispatches
    the signature it loaded (no new one compiled or loaded on a tick)."""
    import subprocess
    import sys

    code = """
import numpy as np
from reparto.framework.world import Pose2D
from reparto.skills.lib import motion_watch as mw
mw.warm_up()
kernel = mw._kernel()
before = list(kernel.signatures)
watch = mw.StallWatch()
ring = np.column_stack([np.cos(np.linspace(0, 6, 200)), np.sin(np.linspace(0, 6, 200))]) * 2.0
for k in range(12):
    watch.update(0.1 * k, Pose2D(0.05 * k, 0.0, 0.0), ring)
assert watch.last is not None, "no comparison was made"
print(len(before), len(kernel.signatures))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["1", "1"]


def test_grid_search_equals_the_brute_force_bit_for_bit():
    # the compiled grid search must give the brute force's numbers exactly
    # (same-seed runs unchanged): real scans of the room, clipped and
    # unclipped points, normals and none, ties between equally near old
    # points, a query far from all of them, one old point
    import numba

    brute = numba.njit(mw._match_errors_brute)
    grid = mw._kernel()
    rng = np.random.default_rng(5)
    m = room()
    prev = scan_base(m, Pose2D(2.0, 1.5, 0.3), rng)
    cur = scan_base(m, Pose2D(2.2, 1.55, 0.35), rng)[::4]
    motions = np.array([mw.scaled_motion(Pose2D(0.2, 0.05, 0.05), a).as_array() for a in np.linspace(0, 1, 6)])
    ties = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0], [-0.1, 0.0], [0.0, 0.1]])
    tie_normals = np.array([[1.0, 0.0], [np.nan, np.nan], [0.0, 1.0], [1.0, 0.0], [0.6, 0.8]])
    cases = [
        (prev, mw.scan_normals(prev), cur, motions, 0.2),
        (prev, np.full_like(prev, np.nan), cur, motions, 0.05),
        (prev, mw.scan_normals(prev), cur + 3.0, motions, 0.2),
        # two old points in one place with different normals: the first is the one
        (ties[::-1].copy(), tie_normals, np.array([[0.1, 0.02], [0.05, 0.0], [9.0, 9.0]]), motions, 0.2),
        (prev[:1].copy(), np.full((1, 2), np.nan), cur, motions, 0.5),
    ]
    for case in cases:
        assert grid(*case).tobytes() == brute(*case).tobytes()
    errs = grid(*cases[0])
    assert 0.0 < errs.min() < 0.2 and errs.max() > errs.min()  # matches made, and they tell the motions apart
    with pytest.raises(ValueError):
        mw.match_errors(prev, cur, Pose2D(0.1, 0.0, 0.0), mw.StallWatch.FRACTIONS, clip_m=0.0)
