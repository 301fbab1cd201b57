"""The holonomic route follower on a kinematic base, and the laser watch."""

import math

import numpy as np
import pytest
from reparto.framework.world import BodyTwist, OccupancyMap, Pose2D, wrap_angle
from reparto.skills.lib import path_tracking as pt

DT = 0.05


def integrate(pose: Pose2D, tw: BodyTwist, dt: float) -> Pose2D:
    """Exact-enough kinematic step of a holonomic base (body twist)."""
    n = 10
    for _ in range(n):
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        pose = Pose2D(
            pose.x + (c * tw.vx - s * tw.vy) * dt / n,
            pose.y + (s * tw.vx + c * tw.vy) * dt / n,
            wrap_angle(pose.yaw + tw.wz * dt / n),
        )
    return pose


def drive(route, start, cfg=None, steps=1500, lag=True):
    tr = pt.PathTracker(route, cfg)
    pose, applied, log = start, BodyTwist(), []
    for _ in range(steps):
        cmd = tr.command(pose, DT)
        # one-step actuation lag, as a real base has
        pose = integrate(pose, applied if lag else cmd, DT)
        applied = cmd
        log.append((pose, cmd))
        if tr.done and abs(cmd.vx) + abs(cmd.vy) + abs(cmd.wz) == 0.0:
            break
    return tr, pose, log


@pytest.mark.parametrize("seed", range(8))
def test_converges_to_goal_pose_within_tolerance(seed):
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.uniform(-1.5, 1.5, (5, 2)), axis=0)
    route = [Pose2D(*pts[0], float(rng.uniform(-3, 3)))]
    route += [Pose2D(*p, 0.0) for p in pts[1:-1]]
    route += [Pose2D(*pts[-1], float(rng.uniform(-3, 3)))]
    tr, pose, log = drive(route, route[0])
    assert tr.done
    goal = route[-1]
    assert math.hypot(pose.x - goal.x, pose.y - goal.y) < 0.05
    assert abs(wrap_angle(pose.yaw - goal.yaw)) < math.radians(3)


def test_respects_speed_and_acceleration_limits():
    cfg = pt.TrackerConfig(max_speed_m_s=0.3, max_accel_m_s2=0.5, max_yaw_rate_rad_s=0.8)
    route = [Pose2D(0, 0, 0), Pose2D(3, 0, 0), Pose2D(3, 3, math.pi)]
    tr, pose, log = drive(route, route[0], cfg, lag=False)
    assert tr.done
    v = np.array([(c.vx, c.vy, c.wz) for _, c in log])
    speed = np.hypot(v[:, 0], v[:, 1])
    assert speed.max() <= 0.3 + 1e-9 and np.abs(v[:, 2]).max() <= 0.8 + 1e-9
    assert speed.max() > 0.29  # it does use the allowed speed
    # world-frame acceleration
    yaws = np.array([p.yaw for p, _ in log])
    prev_yaw = np.concatenate([[0.0], yaws[:-1]])
    vw = np.column_stack(
        [
            np.cos(prev_yaw) * v[:, 0] - np.sin(prev_yaw) * v[:, 1],
            np.sin(prev_yaw) * v[:, 0] + np.cos(prev_yaw) * v[:, 1],
        ]
    )
    acc = np.hypot(*np.diff(vw, axis=0).T) / DT
    assert acc.max() <= 0.5 + 1e-6


def test_stays_near_the_route():
    route = [Pose2D(0, 0, 0), Pose2D(2, 0, 0), Pose2D(2, 2, 0), Pose2D(0, 2, math.pi / 2)]
    tr, pose, log = drive(route, route[0])
    pts = np.array([(p.x, p.y) for p in route])
    dev = max(pt.project_on_polyline(pts, np.array([p.x, p.y]))[2] for p, _ in log)
    assert dev < 0.2  # corners are cut by less than the lookahead


def test_remaining_distance_decreases_to_zero():
    route = [Pose2D(0, 0, 0), Pose2D(4, 0, 0)]
    tr = pt.PathTracker(route)
    assert math.isclose(tr.remaining_m(), 4.0)
    pose = route[0]
    rem = []
    for _ in range(400):
        pose = integrate(pose, tr.command(pose, DT), DT)
        rem.append(tr.remaining_m())
    assert rem[-1] < 0.03 and all(b <= a + 1e-9 for a, b in zip(rem, rem[1:]))


def heading_errors_while_driving(route, start, cfg=None, min_speed_m_s=0.05):
    """Drive ``route``; for every step the base translates faster than
    ``min_speed_m_s``, the angle between its heading and its direction of
    travel (the commanded body-frame velocity): what sweeps a corner of a
    rectangular base sideways."""
    tr, pose, log = drive(route, start, cfg)
    errs = [abs(math.atan2(cmd.vy, cmd.vx)) for _, cmd in log if math.hypot(cmd.vx, cmd.vy) > min_speed_m_s]
    return tr, pose, errs


def test_turns_in_place_before_any_segment_not_only_the_first():
    # issue 10: a 2.9 cm hop at 94 deg, then a long segment turning 169 deg
    # from it; the base must face each segment before driving it
    hop = (0.029 * math.cos(math.radians(94)), 0.029 * math.sin(math.radians(94)))
    h2 = math.radians(94 + 169)
    far = (hop[0] + 2.0 * math.cos(h2), hop[1] + 2.0 * math.sin(h2))
    route = [
        Pose2D(0.0, 0.0, 0.0),
        Pose2D(*hop, math.radians(94)),
        Pose2D(*far, h2),
        Pose2D(far[0] + 2.0 * math.cos(h2), far[1] + 2.0 * math.sin(h2), h2),
    ]
    cfg = pt.TrackerConfig()
    tr, pose, errs = heading_errors_while_driving(route, route[0], cfg)
    assert tr.done and errs
    assert max(errs) <= cfg.turn_in_place_rad + 0.05


@pytest.mark.parametrize("turn_deg", [60, 120, 170])
def test_sharp_vertex_is_a_stop_reached_before_turning(turn_deg):
    h2 = math.radians(turn_deg)
    route = [Pose2D(0.0, 0.0, 0.0), Pose2D(2.0, 0.0, 0.0), Pose2D(2.0 + 2.0 * math.cos(h2), 2.0 * math.sin(h2), h2)]
    cfg = pt.TrackerConfig()
    tr = pt.PathTracker(route, cfg)
    assert tr.is_stop_vertex(1) and not tr.is_stop_vertex(0) and not tr.is_stop_vertex(2)
    tr, pose, errs = heading_errors_while_driving(route, route[0], cfg)
    assert tr.done and max(errs) <= cfg.turn_in_place_rad + 0.05
    # the corner is not cut: the base passes within a few cm of the vertex
    _, _, log = drive(route, route[0], cfg)
    closest = min(math.hypot(p.x - 2.0, p.y) for p, _ in log)
    assert closest < cfg.vertex_tol_m + 0.01


def test_gentle_vertex_is_driven_through():
    route = [Pose2D(0.0, 0.0, 0.0), Pose2D(2.0, 0.0, 0.0), Pose2D(4.0, 0.5, 0.0)]
    tr = pt.PathTracker(route)
    assert not tr.is_stop_vertex(1)
    _, _, log = drive(route, route[0])
    near = [math.hypot(c.vx, c.vy) for p, c in log if math.hypot(p.x - 2.0, p.y) < 0.05]
    assert near and min(near) > 0.1  # no halt


def test_turn_gate():
    tr = pt.PathTracker([Pose2D(0, 0, 0), Pose2D(1, 0, 0)], pt.TrackerConfig(turn_in_place_rad=0.6))
    assert tr.turn_gate(0.2) == 1.0 and tr.turn_gate(-0.3) == 1.0
    assert math.isclose(tr.turn_gate(0.45), 0.5) and tr.turn_gate(-0.6) == 0.0 and tr.turn_gate(2.0) == 0.0
    off = pt.PathTracker([Pose2D(0, 0, 0), Pose2D(1, 0, 0)], pt.TrackerConfig(turn_in_place_rad=0.0))
    assert off.turn_gate(3.0) == 1.0


def test_projection_and_point_at():
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    seg, s, d = pt.project_on_polyline(pts, np.array([2.5, 1.0]))
    assert seg == 1 and math.isclose(s, 3.0) and math.isclose(d, 0.5)
    p, i = pt.point_at(pts, 3.5)
    assert i == 1 and np.allclose(p, [2.0, 1.5])
    assert np.allclose(pt.point_at(pts, 99.0)[0], [2.0, 2.0])


def _project_every_segment(pts, p, first_seg=0):
    """The projection as it was before the segment bound: every segment measured."""
    cum = pt.polyline_lengths(pts)
    best = (first_seg, cum[first_seg], math.inf)
    for i in range(first_seg, len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        ab = b - a
        L2 = float(ab @ ab)
        t = 0.0 if L2 < 1e-12 else float(np.clip((p - a) @ ab / L2, 0.0, 1.0))
        q = a + t * ab
        d = float(np.hypot(*(p - q)))
        if d < best[2] - 1e-9:
            best = (i, cum[i] + t * math.sqrt(L2), d)
    return best


def test_projection_skipping_far_segments_gives_what_measuring_all_gives():
    """The bound only skips segments that cannot win: the same tuple, bit
    for bit, on random routes that loop back over themselves, have
    zero-length segments and ties (points on a vertex)."""
    rng = np.random.default_rng(3)
    skipped = 0
    for _ in range(300):
        n = int(rng.integers(2, 14))
        pts = np.cumsum(rng.normal(0.0, 1.0, (n, 2)), axis=0)
        if n > 3:
            pts[2] = pts[1]  # a zero-length segment
        line = pt.Polyline(pts)
        for p in list(rng.normal(0.0, 2.0, (10, 2)) + pts.mean(axis=0)) + [pts[1].copy(), pts[-1].copy()]:
            for first in (0, n // 2, n - 2):
                assert line.project(p, first) == _project_every_segment(pts, p, first)
        lower = np.hypot(*(pts[0] - line._mid).T) - line._half_m
        skipped += int((lower > 1e-3).sum())
    assert skipped > 0  # the bound did skip segments


def test_unmapped_obstacle_ahead_is_detected_and_mapped_wall_is_not():
    occ = np.zeros((60, 100), bool)
    occ[0, :] = occ[-1, :] = True
    m = OccupancyMap(occ, 0.05, Pose2D(0.0, 0.0, 0.0))
    import cv2

    dist = cv2.distanceTransform((~occ).astype(np.uint8), cv2.DIST_L2, 5) * 0.05
    pose = Pose2D(0.5, 1.5, 0.0)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 181)
    # a box 1 m ahead, plus the two mapped walls at y = 0 and y = 3
    ranges = np.full(181, np.inf)
    ranges[90 - 5 : 90 + 6] = 1.0
    ranges[0] = 1.5 - 0.05
    ranges[-1] = 3.0 - 1.5 - 0.05
    pts = pt.scan_points_world(pose, ranges, angles, Pose2D(0, 0, 0), 0.05, 5.0)
    new = pt.unmapped(pts, m, dist, 0.15)
    assert new.sum() == 11
    route = np.array([[0.5, 1.5], [4.5, 1.5]])
    ahead = pt.points_on_route_ahead(pts[new], route, 0.0, 1.2, 0.35)
    assert ahead.sum() == 11
    assert pt.points_on_route_ahead(pts[new], route, 0.0, 0.5, 0.35).sum() == 0  # 0.5 m + capsule end < 1 m
    # an obstacle beside the route is not in the way
    side = pt.points_on_route_ahead(np.array([[1.5, 2.2]]), route, 0.0, 2.0, 0.35)
    assert not side.any()


def test_stopping_distance():
    assert math.isclose(pt.stopping_distance_m(0.4, 0.8), 0.1)


# --------------------------------------------------------------------------
# the three skills through the Runner, on the kinematic map world of the
# benchmark (no SAPIEN): a box the map lacks blocks the route, the mission
# replans around it


def _bench_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "bench" / "navigation.py"
    spec = importlib.util.spec_from_file_location("bench_navigation", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


REPLAN = """
mission: replan_around_box
tree:
  sequence:
    children:
      - localize_global: {mode: local, initial_pose: {x: 5.0, y: 1.4, yaw: 0.0}, initial_std_m: 0.05, initial_std_yaw_rad: 0.05}
      - retry:
          attempts: 3
          child:
            sequence:
              children:
                - plan_route: {goal: {x: 9.0, y: 1.6, yaw: 0.0}}
                - follow_path: {}
"""


def test_blocked_route_fails_path_blocked_then_replan_arrives():
    nav = _bench_module()
    site, robot = nav.office()
    m = site.map
    extra = np.zeros_like(m.occupied)
    # a 0.3 m box in room D, on the straight line from start to goal
    r0, c0 = m.world_to_cell(6.85, 1.35)
    r1, c1 = m.world_to_cell(7.15, 1.65)
    extra[r0 : r1 + 1, c0 : c1 + 1] = True
    w = nav.MapWorld(site, robot, Pose2D(5.0, 1.4, 0.0), seed=0, extra_occupied=extra)
    outcome, runner = nav.run_mission(REPLAN, w, seed=0)
    obstacles = nav.py_trees_get("map_obstacles")
    assert obstacles is not None and len(obstacles) >= 3  # follow_path failed path_blocked once
    pts = np.asarray(obstacles)
    assert np.all((np.abs(pts[:, 0] - 7.0) < 0.3) & (np.abs(pts[:, 1] - 1.5) < 0.3))
    assert outcome.status == "SUCCESS", outcome.reason
    assert math.hypot(w.pose.x - 9.0, w.pose.y - 1.6) < 0.05 and not w.collided


def test_far_from_points():
    known = np.array([[0.0, 0.0], [1.0, 0.0]])
    pts = np.array([[0.05, 0.0], [0.5, 0.0], [1.0, 0.3], [3.0, 3.0]])
    assert pt.far_from_points(pts, known, 0.1).tolist() == [False, True, True, True]
    assert pt.far_from_points(pts, np.zeros((0, 2)), 0.1).all()


# --------------------------------------------------------------------------
# the base not moving as commanded (issue 10 §5): on the map world with
# contact blocking the base while its wheels (the odometry) run on

GO = """
mission: drive_into_something
tree:
  sequence:
    children:
      - localize_global: {mode: local, initial_pose: {x: 5.0, y: 1.4, yaw: 0.0}, initial_std_m: 0.05, initial_std_yaw_rad: 0.05}
      - plan_route: {goal: {x: 9.0, y: 1.5, yaw: 0.0}}
      - follow_path: {%s}
"""


def _box(m, x0, y0, x1, y1):
    extra = np.zeros_like(m.occupied)
    r0, c0 = m.world_to_cell(x0, y0)
    r1, c1 = m.world_to_cell(x1, y1)
    extra[r0 : r1 + 1, c0 : c1 + 1] = True
    return extra


def _leaf_feedback(outcome) -> str:
    return outcome.failure_chain[-1]["feedback"] if outcome.failure_chain else ""


def test_base_held_by_what_the_laser_cannot_see_fails_stalled():
    nav = _bench_module()
    site, robot = nav.office()
    hidden = _box(site.map, 6.9, 1.2, 7.1, 1.8)  # under the laser's plane, on the route
    w = nav.MapWorld(site, robot, Pose2D(5.0, 1.4, 0.0), seed=0, hidden_occupied=hidden, block_on_contact=True)
    outcome, _ = nav.run_mission(GO % "", w, seed=0, time_limit_s=60.0)
    assert outcome.status == "FAILURE" and _leaf_feedback(outcome).startswith("stalled:"), (
        outcome.reason,
        outcome.failure_chain,
    )
    assert w.collided  # it did hit the box, and did not push on for long
    assert outcome.sim_time_s < 20.0


def test_driving_into_a_seen_obstacle_fails_collision():
    nav = _bench_module()
    site, robot = nav.office()
    box = _box(site.map, 6.95, 1.4, 7.05, 1.5)  # a post: too thin to upset the localization
    w = nav.MapWorld(site, robot, Pose2D(5.0, 1.4, 0.0), seed=0, extra_occupied=box, block_on_contact=True)
    # the route watch turned off (it would stop in front of the box): contact is what is left
    outcome, _ = nav.run_mission(GO % "unmapped_dist_m: 2.0", w, seed=0, time_limit_s=60.0)
    assert outcome.status == "FAILURE" and _leaf_feedback(outcome).startswith("collision:"), (
        outcome.reason,
        outcome.failure_chain,
    )


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5])
def test_arrival_is_not_biased_short_along_the_heading(yaw):
    # issue 10: it stopped on entering the tolerance, i.e. on its edge, 2 cm short
    c, s = math.cos(yaw), math.sin(yaw)
    route = [Pose2D(0.0, 0.0, yaw), Pose2D(3.0 * c, 3.0 * s, yaw)]
    cfg = pt.TrackerConfig()
    tr, pose, _ = drive(route, route[0], cfg)
    assert tr.done
    along = c * (pose.x - route[-1].x) + s * (pose.y - route[-1].y)
    assert abs(along) <= 0.25 * cfg.goal_tol_m + 0.002, along  # well inside the 2 cm tolerance
