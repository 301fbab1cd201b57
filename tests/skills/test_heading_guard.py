"""The footprint's clearance on the obstacle grid, the heading guard's
choice, and the tracker driving a slanted route through a narrow gap."""

import math

import numpy as np
import pytest
from reparto.framework.world import OccupancyMap, Pose2D
from reparto.skills.lib import footprint as fp
from reparto.skills.lib import path_tracking as pt
from test_path_tracking import DT, integrate

FOOT = (0.58, 0.38)
RES = 0.05
WALL_Y = 1.15
"""The corridor's north wall's face, metres."""
CRATE = (1.8, 2.2, 0.55)
"""The crate's x span and its north face: the gap is 0.6 m, as in office_blocked."""


def gap_map() -> OccupancyMap:
    """A 5 x 1.6 m corridor floor: walls south of y = 0 and north of
    WALL_Y, a crate narrowing it to 0.6 m at x 1.8..2.2."""
    rows, cols = int(1.6 / RES), int(5.0 / RES)
    yc = (np.arange(rows) + 0.5) * RES
    xc = (np.arange(cols) + 0.5) * RES
    occ = np.zeros((rows, cols), bool)
    occ[yc < 0.0 + RES, :] = True
    occ[yc > WALL_Y, :] = True
    occ[np.ix_(yc < CRATE[2], (xc > CRATE[0]) & (xc < CRATE[1]))] = True
    return OccupancyMap(occ, RES, Pose2D(0.0, 0.0, 0.0))


def true_clearance_m(pose: Pose2D) -> float:
    """The rectangle's clearance to the wall and the crate, from their
    geometry (not the grid)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    hx, hy = FOOT[0] / 2, FOOT[1] / 2
    corners = [(pose.x + c * a - s * b, pose.y + s * a + c * b) for a in (-hx, hx) for b in (-hy, hy)]
    wall = min(WALL_Y - y for _, y in corners)
    ys_over_crate = [y for x, y in corners if CRATE[0] <= x <= CRATE[1]]
    # a corner over the crate's span, or the crate's corners inside the base's side
    crate = min([y - CRATE[2] for y in ys_over_crate], default=math.inf)
    for cx in CRATE[:2]:
        # the crate's top corner against the rectangle (point-in-rectangle distance, base frame)
        dx, dy = cx - pose.x, CRATE[2] - pose.y
        bx, by = c * dx + s * dy, -s * dx + c * dy
        out = math.hypot(max(0.0, abs(bx) - hx), max(0.0, abs(by) - hy))
        crate = min(crate, out if out > 0 else -1.0)
    return min(wall, crate)


def test_outline_runs_round_the_rectangle():
    pts = fp.footprint_outline_base(FOOT, step_m=0.03)
    assert np.allclose(np.abs(pts).max(axis=0), [0.29, 0.19])
    on_edge = np.isclose(np.abs(pts[:, 0]), 0.29) | np.isclose(np.abs(pts[:, 1]), 0.19)
    assert on_edge.all()
    for corner in [(0.29, 0.19), (0.29, -0.19), (-0.29, 0.19), (-0.29, -0.19)]:
        assert np.isclose(pts, corner).all(axis=1).any()
    # neighbours along each side no further apart than the step
    top = np.sort(pts[np.isclose(pts[:, 1], 0.19), 0])
    assert np.diff(top).max() <= 0.03 + 1e-9


def test_distance_grid_counts_recorded_points():
    m = gap_map()
    d0 = fp.obstacle_distance_m(m)
    at = fp.distance_at_m(m, d0, 3.5, 0.8)
    assert at == pytest.approx(WALL_Y - 0.8, abs=0.03)
    d1 = fp.obstacle_distance_m(m, [[3.5, 0.6]])
    assert fp.distance_at_m(m, d1, 3.5, 0.8) == pytest.approx(0.2 - RES / 2, abs=0.03)
    assert fp.distance_at_m(m, d1, -1.0, 0.8) == 0.0  # off the map


def test_clearance_in_the_gap_depends_on_the_heading():
    m = gap_map()
    d = fp.obstacle_distance_m(m)
    out = fp.footprint_outline_base(FOOT)
    along, slanted = fp.footprint_clearances_m(2.0, 0.88, [0.0, math.radians(20)], out, m, d)
    assert along == pytest.approx(WALL_Y - 0.88 - 0.19, abs=0.02)
    assert slanted < 0.01
    assert true_clearance_m(Pose2D(2.0, 0.88, math.radians(20))) < 0.0


def test_compiled_clearances_equal_numpys_bit_for_bit():
    # the guard's compiled kernel must choose exactly as the numpy code did
    # (same-seed runs unchanged): places in the gap, near and off the
    # map's edges, with a recorded point, at yaws all round
    m = gap_map()
    d = fp.obstacle_distance_m(m, [[3.5, 0.6], [0.02, 0.3]])
    assert d.dtype == np.float32  # what the kernel was warmed for
    out = fp.footprint_outline_base(FOOT)
    rng = np.random.default_rng(3)
    xs = np.concatenate([[2.0, 0.1, 4.95, -0.2, 3.0], rng.uniform(-0.5, 5.5, 40)])
    ys = np.concatenate([[0.88, 0.3, 1.5, 0.5, 0.8], rng.uniform(-0.3, 1.9, 40)])
    yaws = np.concatenate([2.0 * math.pi * np.arange(120) / 120, rng.uniform(-4.0, 4.0, 30)])
    seen = []
    for p, k in [(0, 1), (4, 1), (1, 3), *((p, 3) for p in range(5, len(xs), 3))]:
        x, y = xs[p : p + k], ys[p : p + k]
        ref = np.min([fp.footprint_clearances_m(a, b, yaws, out, m, d) for a, b in zip(x, y)], axis=0)
        got = fp.footprint_clearances_at_m(x, y, yaws, out, m, d)
        assert got.tobytes() == ref.tobytes()
        seen.append(ref)
        one = fp.footprint_clearances_at_m(x[:1], y[:1], yaws[5:6], out, m, d)
        assert one.tobytes() == fp.footprint_clearances_m(x[0], y[0], yaws[5:6], out, m, d).tobytes()
    seen = np.concatenate(seen)
    assert (seen > 0.04).any() and (seen == 0).any()  # clear places and touching ones were checked


def test_sweep_clear():
    c = np.array([0.1, 0.1, 0.0, 0.1, 0.1, 0.1, 0.1, 0.1])
    assert fp.sweep_clear(c, 0, 1, 0.05)
    assert not fp.sweep_clear(c, 0, 3, 0.05)  # through the blocked yaw
    assert fp.sweep_clear(c, 0, 5, 0.05)  # the short way round the other side
    assert fp.sweep_clear(c, 2, 3, 0.05)  # already too close: turning away is allowed


def test_choose_heading_keeps_clear_headings_and_turns_off_slanted_ones():
    n = 120
    grid = 2 * math.pi * np.arange(n) / n
    all_clear = np.full(n, 1.0)
    # nothing in the way: the travel heading
    assert fp.choose_heading(0.3, 0.3, lambda y: np.ones(len(y)), all_clear, 0.04) == 0.3

    # only |yaw| <= 9 deg fits ahead: the fitting yaw nearest the travel heading
    def fits(yaws):
        return np.where(np.abs((np.asarray(yaws) + math.pi) % (2 * math.pi) - math.pi) <= math.radians(9.1), 0.1, 0.0)

    yaw = fp.choose_heading(math.radians(18), math.radians(18), fits, all_clear, 0.04)
    assert yaw == pytest.approx(math.radians(9), abs=1e-6)
    # turning toward the travel heading is blocked where the base is: the opposite, driving backwards
    blocked_turn = np.where((grid > 0.5) & (grid < 3.0), 0.0, 1.0)

    def along_only(yaws):  # ahead, only the travel heading or its opposite fits
        return np.where(np.isclose(np.sin(yaws), 0.0, atol=1e-9), 0.1, 0.0)

    yaw = fp.choose_heading(3.1, 0.0, along_only, blocked_turn, 0.04)
    assert abs(abs(yaw) - math.pi) < 1e-6
    # nothing fits: the travel heading, as without a guard, or the heading with the most clearance
    assert fp.choose_heading(0.2, 0.2, lambda y: np.zeros(len(y)), all_clear, 0.04) == 0.2

    def most_at_zero(yaws):
        return 0.03 - 0.01 * np.abs((np.asarray(yaws) + math.pi) % (2 * math.pi) - math.pi)

    assert abs(fp.choose_heading(0.2, 0.2, most_at_zero, all_clear, 0.04)) <= math.radians(
        1.5
    )  # the candidate nearest 0


@pytest.mark.parametrize("guarded", [False, True])
def test_slanted_route_through_the_gap(guarded):
    """A route whose vertex lies in the gap, reached on a 16 deg slant:
    facing the segment touches the wall; the guard keeps the footprint
    clear (measured on the geometry, not the grid) and still arrives."""
    m = gap_map()
    route = [Pose2D(0.5, 0.45, 0.0), Pose2D(2.0, 0.9, 0.0), Pose2D(3.6, 0.45, 0.0)]
    for i in range(1, len(route)):
        a, b = route[i - 1], route[i]
        route[i] = Pose2D(b.x, b.y, math.atan2(b.y - a.y, b.x - a.x))
    route[-1] = Pose2D(3.6, 0.45, 0.0)
    tr = pt.PathTracker(route)
    if guarded:
        tr.heading_guard = fp.HeadingGuard(m, fp.obstacle_distance_m(m), FOOT, 0.04)
    pose, applied, poses = route[0], None, []
    for _ in range(2000):
        cmd = tr.command(pose, DT)
        pose = integrate(pose, applied or cmd, DT)  # one step of actuation lag
        applied = cmd
        poses.append(pose)
        if tr.done:
            break
    least = min(true_clearance_m(p) for p in poses)
    if guarded:
        assert tr.done and math.hypot(pose.x - 3.6, pose.y - 0.45) < 0.05
        assert least > 0.02
    else:
        assert least < 0.01  # the case the guard is for


def test_warm_up_loads_the_kernel_the_guard_calls():
    """In a fresh process: after warm_up(), the guard driving a route
    through the gap dispatches the signature it loaded (none is compiled
    or loaded on a tick)."""
    import subprocess
    import sys
    from pathlib import Path

    code = """
from reparto.framework.world import Pose2D
from reparto.skills.lib import footprint as fp
from reparto.skills.lib import path_tracking as pt
from test_heading_guard import FOOT, gap_map
fp.warm_up()
before = list(fp._kernel().signatures)
m = gap_map()
tr = pt.PathTracker([Pose2D(0.5, 0.45, 0.0), Pose2D(2.0, 0.9, 0.29), Pose2D(3.6, 0.45, 0.0)])
tr.heading_guard = fp.HeadingGuard(m, fp.obstacle_distance_m(m), FOOT, 0.04)
calls = []
guard = tr.heading_guard._clearance
tr.heading_guard._clearance = lambda *a: calls.append(1) or guard(*a)
pose = Pose2D(0.5, 0.45, 0.0)
for _ in range(300):
    cmd = tr.command(pose, 0.05)
    pose = pose.compose(Pose2D(cmd.vx * 0.05, cmd.vy * 0.05, cmd.wz * 0.05))
assert calls, "the guard computed no clearance"
print(len(before), len(fp._kernel().signatures))
"""
    here = Path(__file__).parent  # the helpers above import from here
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=here)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["1", "1"]
