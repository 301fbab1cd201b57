"""Navigation benchmark: MCL update rate, planner speed, and success rates.

Prints one JSON object. The success-rate trials (global localization,
tracking error, arrival) run the real skills through the real Runner, but on
:class:`MapWorld`, a kinematic backend written here: the base follows the
commanded twist exactly (the wheel odometry drifts with seeded slip noise)
and the laser is simulated by ray casting on the office *map* grid (plus any
extra boxes), not by SAPIEN's PhysX. That is what keeps 100+ trials inside
the benchmark budget. The ``*_sapien`` keys come from the same skills in
the SAPIEN world (PhysX base and laser, graded by its ground truth), fewer
trials, two worker processes. Usage::

    python bench/navigation.py [--quick] [--no-sapien | --sapien-routes-only] [--routes N]
    python bench/navigation.py --speed    # only mcl.* and plan.* (a few minutes)
    python bench/navigation.py --only-routes --routes 8   # first_hop_fraction, collision_free_rate: minutes
    python bench/navigation.py --sapien-routes-only --routes 8 --global-trials 20   # + SAPIEN global trials
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from reparto.framework.world import BodyTwist, LaserScan, Odometry, Pose2D, RobotInfo, SiteInfo, wrap_angle
from reparto.skills.lib import grid_planner as gp
from reparto.skills.lib import mcl

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))


# --------------------------------------------------------------------------
# a kinematic backend on the map


class MapWorld:
    """World + GroundTruth + backend on an occupancy grid (see module doc).

    ``extra_occupied`` adds physical obstacles the site map does not show.
    ``hidden_occupied`` adds obstacles the base hits but the laser does not
    see (lower than its beam plane). With ``block_on_contact`` a step that
    would put the footprint into an obstacle leaves the base where it is
    while the odometry counts the commanded motion (the wheels spin, as on
    the SAPIEN base); otherwise the base passes through and ``collided``
    records it.
    Laser: 240 beams over 240 deg, 5.6 m, 10 Hz, 1 cm noise, mounted at
    ``robot.extras['T_base_laser_xyz_m']``.
    """

    def __init__(
        self,
        site: SiteInfo,
        robot: RobotInfo,
        start: Pose2D,
        seed: int = 0,
        extra_occupied: np.ndarray | None = None,
        slip: float = 0.02,
        hidden_occupied: np.ndarray | None = None,
        block_on_contact: bool = False,
    ):
        self._site, self._robot = site, robot
        self.world, self.truth = self, self
        self.rng = np.random.default_rng(seed)
        self.pose = start
        self.odom_pose = Pose2D(0.0, 0.0, 0.0)
        self.cmd = BodyTwist()
        self.t = 0.0
        self.slip = slip
        self.physical = site.map.occupied | (extra_occupied if extra_occupied is not None else False)
        from reparto.framework.world import OccupancyMap

        self.physical_map = OccupancyMap(self.physical, site.map.resolution_m, site.map.origin)
        self.solid = self.physical | (hidden_occupied if hidden_occupied is not None else False)
        self.block_on_contact = block_on_contact
        lx, ly, _ = robot.extras.get("T_base_laser_xyz_m", (0.3, 0.0, 0.0))
        self.T_base_laser = Pose2D(float(lx), float(ly), 0.0)
        self.angles = np.linspace(-math.radians(120), math.radians(120), 240)
        self.collided = False
        self._scan = None
        self._scan_t = -1.0
        self._make_scan()

    # World
    def time_s(self) -> float:
        return self.t

    def site(self) -> SiteInfo:
        return self._site

    def robot(self) -> RobotInfo:
        return self._robot

    def set_base_twist(self, twist: BodyTwist) -> None:
        r = self._robot
        v = math.hypot(twist.vx, twist.vy)
        k = min(1.0, r.max_speed_m_s / v) if v > 0 else 1.0
        self.cmd = BodyTwist(
            twist.vx * k, twist.vy * k, float(np.clip(twist.wz, -r.max_yaw_rate_rad_s, r.max_yaw_rate_rad_s))
        )

    def set_wheel_speeds(self, wheel_rad_s) -> None:
        raise NotImplementedError("MapWorld takes body twists only")

    def odometry(self) -> Odometry:
        return Odometry(self.t, self.odom_pose, self.cmd)

    def laser_scan(self) -> LaserScan:
        return self._scan

    # GroundTruth
    def robot_pose(self) -> Pose2D:
        return self.pose

    def object_poses(self):
        return {}

    def in_collision(self) -> bool:
        return self.collided

    # backend
    def step(self, dt_s: float) -> None:
        c = self.cmd
        d = Pose2D(c.vx * dt_s, c.vy * dt_s, c.wz * dt_s)
        before = self.pose
        self.pose = self.pose.compose(d)
        if self.block_on_contact and self.footprint_hits():
            self.pose = before
            self.collided = True
        noisy = Pose2D(
            d.x * (1 + self.slip * self.rng.standard_normal()),
            d.y * (1 + self.slip * self.rng.standard_normal()),
            d.yaw * (1 + self.slip * self.rng.standard_normal()),
        )
        self.odom_pose = self.odom_pose.compose(noisy)
        self.t += dt_s
        self.collided |= self.footprint_hits()
        if self.t - self._scan_t >= 0.1 - 1e-9:
            self._make_scan()

    def close(self) -> None:
        pass

    def footprint_hits(self) -> bool:
        L, W = self._robot.footprint_xy_m
        u, v = np.meshgrid(np.linspace(-L / 2, L / 2, 24), np.linspace(-W / 2, W / 2, 16))
        c, s = math.cos(self.pose.yaw), math.sin(self.pose.yaw)
        x = self.pose.x + c * u - s * v
        y = self.pose.y + s * u + c * v
        r, col = self._site.map.world_to_cell(x, y)
        ok = (r >= 0) & (r < self.physical.shape[0]) & (col >= 0) & (col < self.physical.shape[1])
        return bool((~ok).any() or self.solid[r[ok], col[ok]].any())

    def _make_scan(self) -> None:
        lp = self.pose.compose(self.T_base_laser)
        r = mcl.simulate_scan(self.physical_map, lp, self.angles, 5.6)
        r = r + self.rng.normal(0.0, 0.01, len(r))
        self._scan = LaserScan(
            self.t, float(self.angles[0]), float(self.angles[1] - self.angles[0]), 0.02, 5.6, r, self.T_base_laser
        )
        self._scan_t = self.t


def office():
    from reparto.framework.scene import load_scene
    from reparto.framework.sim.youbot import robot_info

    return load_scene(ROOT / "scenes" / "office.yaml").site_info(), robot_info()


def random_free_pose(site: SiteInfo, rng, clearance_m: float = 0.45) -> Pose2D:
    free = mcl.free_cells_world(site.map, clearance_m)
    xy = free[rng.integers(len(free))]
    return Pose2D(float(xy[0]), float(xy[1]), float(rng.uniform(-math.pi, math.pi)))


def run_mission(text: str, backend, seed: int = 0, time_limit_s: float = 200.0):
    from reparto.framework.mission import parse_mission
    from reparto.framework.runner import Runner

    mission = parse_mission(text)
    runner = Runner(mission, backend=backend, seed=seed, time_limit_s=time_limit_s)
    outcome = runner.run()
    return outcome, runner


# --------------------------------------------------------------------------
# benchmarks


def bench_mcl(site: SiteInfo, quick: bool) -> dict:
    """Update rate of the skills' filter (steady state, in blocks of updates:
    median and spread over the blocks) and of the thesis' method written
    three ways (bench/_mcl_baselines.py), all on the same scan, timed warm;
    speedups are ratios of medians.

    The filter's rates are updates per CPU second of this process
    (``time.process_time``: on a shared machine a wall clock counts the
    neighbours' work too); ``*_wall`` beside them are the same blocks by
    the wall clock. The numba and numpy filters' blocks alternate, so both
    see the same machine."""
    from _mcl_baselines import naive_update, plain_update, vectorized_update
    from _stats import figure, time_calls

    rng = np.random.default_rng(0)
    truth = Pose2D(5.0, 4.0, 0.3)
    angles = np.linspace(-2.09, 2.09, 240)
    sel = mcl.select_beams(240, 60)
    r = mcl.simulate_scan(site.map, truth, angles, 5.6)
    bx, by = mcl.scan_endpoints_base(r[sel], angles[sel], Pose2D(0, 0, 0), 0.02, 5.6)
    bx, by = bx[:60], by[:60]
    out: dict = {}
    for n in (1000, 10000):
        filters = {}
        for impl in ("numba", "numpy"):
            pf = mcl.ParticleFilter(site.map, mcl.MCLConfig(particles=n), seed=1)
            pf.field.impl = impl
            pf.init_local(truth, 0.3, 0.3)
            for _ in range(20):  # warm-up: JIT and the per-sigma tables (steady state is measured)
                pf.predict(np.array([0.01, 0.0, 0.005]))
                pf.correct(bx, by, force_resample=True)
            filters[impl] = pf
        block = 3 if quick else (30 if n == 1000 else 10)
        cpu: dict = {impl: [] for impl in filters}
        wall: dict = {impl: [] for impl in filters}
        for _ in range(10):
            for impl, pf in filters.items():
                c0, w0 = time.process_time(), time.perf_counter()
                for _ in range(block):
                    pf.predict(np.array([0.01, 0.0, 0.005]))
                    pf.correct(bx, by, force_resample=True)
                cpu[impl].append(block / (time.process_time() - c0))
                wall[impl].append(block / (time.perf_counter() - w0))
        for impl in filters:
            key = f"update_hz_{n}x60" if impl == "numba" else f"numpy_update_hz_{n}x60"
            figure(out, key, cpu[impl], higher_is_better=True)
            figure(out, key + "_wall", wall[impl], higher_is_better=True)
    # the thesis' method: per-particle ray casting of every beam, three ways
    parts = mcl.ParticleFilter(site.map, seed=2)
    parts.init_local(truth, 0.3, 0.3, n=1000)
    p0 = parts.particles.copy()
    z, a, delta = r[sel][:60], angles[sel][:60], np.array([0.01, 0.0, 0.005])
    repeats = {
        "plain": (1, 1) if quick else (5, 1),
        "numpy": (2, 1) if quick else (7, 1),
        "naive_repo": (1, 0) if quick else (3, 0),
    }  # (timed, warm-up); the naive one has nothing to warm
    for name, fn in (("plain", plain_update), ("numpy", vectorized_update), ("naive_repo", naive_update)):
        timed, warm = repeats[name]
        times = time_calls(
            lambda fn=fn: fn(site.map, p0, z, a, 5.6, 0.1, delta, rng), timed, warmup=warm, clock=time.process_time
        )  # CPU seconds, as the filter's rates: the speedups are ratios of like measures
        figure(out, f"baseline_{name}_hz_1000x60", [1.0 / t for t in times], higher_is_better=True)
    ours = out["update_hz_1000x60"]
    out["speedup_vs_plain_raycast"] = round(ours / out["baseline_plain_hz_1000x60"], 1)
    out["speedup_vs_numpy_raycast"] = round(ours / out["baseline_numpy_hz_1000x60"], 1)
    out["speedup_vs_naive_repo_baseline"] = round(ours / out["baseline_naive_repo_hz_1000x60"], 1)
    out["numba_vs_numpy_10000x60"] = round(out["update_hz_10000x60"] / out["numpy_update_hz_10000x60"], 2)
    return out


def bench_plan(site: SiteInfo, robot: RobotInfo, quick: bool) -> dict:
    """Planning time of plan_route's planner (:func:`planner_for`: narrow
    passages on) between every ordered pair of the office's table approach
    poses, per CPU second of this process (``*_wall`` beside it: the same
    plans by the wall clock), the slowest pair's median, and the grid A*
    against the thesis' networkx search on the pixel graph (the same
    optimal cost)."""
    from _planner_baselines import networkx_pixel_graph, networkx_pixel_graph_plan  # networkx imported before timing
    from reparto.skills.plan_route import planner_for

    planner = planner_for(site.map, robot.footprint_xy_m)
    start, goal = site.tables["table_C"].approach, site.tables["table_D"].approach
    names = sorted(site.tables)
    pairs = [(a, b) for a in names for b in names if a != b]
    res = planner.plan(start, goal)
    s_rc, g_rc = planner._snap(planner.cell_of(start.x, start.y)), planner._snap(planner.cell_of(goal.x, goal.y))
    times, walls = [], []
    per_pair: dict = {p: [] for p in pairs}
    for _ in range(5 if quick else 20):
        for a, b in pairs:
            c0, w0 = time.process_time(), time.perf_counter()
            planner.plan(site.tables[a].approach, site.tables[b].approach)
            times.append(time.process_time() - c0)
            walls.append(time.perf_counter() - w0)
            per_pair[(a, b)].append(times[-1])
    slowest = max(per_pair, key=lambda p: float(np.median(per_pair[p])))
    t0 = time.perf_counter()
    graph = networkx_pixel_graph(planner.blocked)
    build_s = time.perf_counter() - t0
    nx_times, nx_cost = [], None
    for _ in range(3 if quick else 10):  # CPU seconds, as the A* below
        t0 = time.process_time()
        _, nx_cost = networkx_pixel_graph_plan(graph, s_rc, g_rc)
        nx_times.append(time.process_time() - t0)
    a_times = []
    for _ in range(50):
        t0 = time.process_time()
        _, cost = gp.astar(planner.blocked, s_rc, g_rc)
        a_times.append(time.process_time() - t0)
    from _stats import figure

    out: dict = {}
    figure(out, "ms_office", [1e3 * t for t in times], higher_is_better=False)
    figure(out, "ms_office_wall", [1e3 * t for t in walls], higher_is_better=False)
    out["ms_office_slowest_pair"] = {
        "pair": "-".join(slowest),
        "ms": round(1e3 * float(np.median(per_pair[slowest])), 3),
    }
    figure(out, "astar_ms_office_C_to_D", [1e3 * t for t in a_times], higher_is_better=False)
    figure(out, "networkx_ms_office_C_to_D", [1e3 * t for t in nx_times], higher_is_better=False)
    return {
        **out,
        "networkx_graph_build_ms": round(1e3 * build_s, 1),
        "speedup_vs_networkx_pixel_graph": round(float(np.median(nx_times)) / float(np.median(a_times)), 1),
        "cost_diff_vs_networkx_cells": abs(cost - nx_cost),
        "route_length_m_C_to_D": round(res.cost_m, 3),
        "grid_shape": list(site.map.shape),
        "planner": "plan_route's (narrow passages), every ordered pair of table approaches",
    }


def bench_first_hop(site: SiteInfo, robot: RobotInfo, n: int, seed: int = 0) -> dict:
    """Plans of plan_route's planner between ``n`` random office start/goal
    pairs: how many begin (end) with a waypoint closer than one grid cell
    to the start (goal). Starts are continuous poses anywhere the planner
    accepts a start (the estimate is never a cell centre), goals a table's
    approach pose or a random free pose, yaws uniform."""
    from reparto.skills.plan_route import planner_for

    planner = planner_for(site.map, robot.footprint_xy_m)
    res = site.map.resolution_m
    rng = np.random.default_rng(seed)
    starts = mcl.free_cells_world(site.map, planner.contact_radius_m + res)
    goals = mcl.free_cells_world(site.map, 0.45)
    names = sorted(site.tables)
    planned = first = last = backwards = 0
    for _ in range(n):
        s = starts[rng.integers(len(starts))] + rng.uniform(-res / 2, res / 2, 2)
        start = Pose2D(float(s[0]), float(s[1]), float(rng.uniform(-math.pi, math.pi)))
        if rng.random() < 0.5:
            goal = site.tables[names[rng.integers(len(names))]].approach
        else:
            g = goals[rng.integers(len(goals))]
            goal = Pose2D(float(g[0]), float(g[1]), float(rng.uniform(-math.pi, math.pi)))
        route = planner.plan(start, goal).route
        if len(route) < 2 or math.hypot(goal.x - start.x, goal.y - start.y) < res:
            continue
        planned += 1
        a, b = route[0], route[1]
        if math.hypot(b.x - a.x, b.y - a.y) < res:
            first += 1
            if len(route) > 2:
                c = route[2]
                turn = wrap_angle(math.atan2(c.y - b.y, c.x - b.x) - math.atan2(b.y - a.y, b.x - a.x))
                backwards += abs(turn) > math.pi / 2
        y, z = route[-2], route[-1]
        last += math.hypot(z.x - y.x, z.y - y.y) < res
    return {
        "first_hop_fraction": first / planned,
        "first_hop_backwards_fraction": backwards / planned,
        "last_hop_fraction": last / planned,
        "first_hop_plans": planned,
    }


LOCALIZE = """
mission: bench_localize
tree:
  localize_global: {particles: %d, particles_global: %d, timeout_s: 60, seed: %d, track: false}
"""

NAVIGATE = """
mission: bench_navigate
tree:
  sequence:
    children:
      - localize_global: {mode: local, initial_pose: {x: %f, y: %f, yaw: %f}, initial_std_m: 0.1, initial_std_yaw_rad: 0.1, particles: 1000}
      - plan_route: {goal: {x: %f, y: %f, yaw: %f}}
      - follow_path: {}
"""


def bench_global(site, robot, trials: int, particles: int, particles_global: int) -> dict:
    rng = np.random.default_rng(42)
    ok, times, travel, collisions = 0, [], [], 0
    for i in range(trials):
        start = random_free_pose(site, rng)
        w = MapWorld(site, robot, start, seed=i)
        outcome, runner = run_mission(LOCALIZE % (particles, particles_global, i), w, seed=i, time_limit_s=61.0)
        est = py_trees_get("robot_pose_est")
        good = False
        if outcome.status == "SUCCESS" and est is not None:
            t = w.pose
            good = math.hypot(est.x - t.x, est.y - t.y) < 0.10 and abs(wrap_angle(est.yaw - t.yaw)) < math.radians(5)
        collisions += w.collided
        if good:
            ok += 1
            times.append(w.t)
            travel.append(math.hypot(w.pose.x - start.x, w.pose.y - start.y))
    return {
        "global_success_rate": ok / trials,
        "global_trials": trials,
        "global_particles": particles_global,
        "global_particles_tracking": particles,
        "global_median_time_s": round(float(np.median(times)), 2) if times else None,
        "global_median_displacement_m": round(float(np.median(travel)), 3) if travel else None,
        "global_collisions": collisions,
        "laser": "simulated on the map grid (MapWorld), not PhysX",
    }


def py_trees_get(key):
    import py_trees

    return py_trees.blackboard.Blackboard.storage.get("/" + key)


class TrackingProbe:
    """Wraps a MapWorld so every step records the estimate's error."""

    def __init__(self, w: MapWorld):
        self.w, self.world, self.truth = w, w, w
        self.errors: list[float] = []

    def step(self, dt):
        self.w.step(dt)
        est = py_trees_get("robot_pose_est")
        if est is not None and py_trees_get("route") is not None:
            self.errors.append(math.hypot(est.x - self.w.pose.x, est.y - self.w.pose.y))

    def close(self):
        pass


def bench_routes(site, robot, n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    names = list(site.tables) + list(site.locations)
    arrived, errs, maxes, collisions, failures = 0, [], [], 0, []
    for i in range(n):
        start = random_free_pose(site, rng)
        if rng.random() < 0.5:
            g = site.tables[names[rng.integers(len(site.tables))]].approach
        else:
            g = random_free_pose(site, rng)
        w = MapWorld(site, robot, start, seed=1000 + i)
        probe = TrackingProbe(w)
        outcome, _ = run_mission(NAVIGATE % (start.x, start.y, start.yaw, g.x, g.y, g.yaw), probe, seed=i)
        t = w.pose
        ok = (
            outcome.status == "SUCCESS"
            and math.hypot(t.x - g.x, t.y - g.y) < 0.05
            and abs(wrap_angle(t.yaw - g.yaw)) < math.radians(3)
            and not w.collided
        )
        arrived += ok
        collisions += w.collided
        if not ok:
            failures.append(f"{outcome.status}: {outcome.reason}"[:120])
        if probe.errors:
            errs.extend(probe.errors)
            maxes.append(max(probe.errors))
    return {
        "arrived": arrived,
        "trials": n,
        "collisions": collisions,
        "errors": errs,
        "max": maxes,
        "failures": failures[:5],
    }


# --------------------------------------------------------------------------
# the same skills in SAPIEN (PhysX base and laser), graded by ground truth


def footprint_corners(pose: Pose2D, footprint_xy_m) -> np.ndarray:
    """The base's footprint rectangle in the world, ``4 x 2``, counter-clockwise."""
    from reparto.framework.batch.grade import rectangle_corners

    return rectangle_corners(pose, footprint_xy_m)


def rectangle_clearance_m(rect: np.ndarray, boxes: np.ndarray) -> float:
    """Least distance (metres) between a rectangle (``4 x 2`` corners) and
    any of ``boxes`` (``M x 4 x 2``); 0 where they overlap (the batch
    grader's polygon clearance)."""
    from reparto.framework.batch.grade import polygon_clearances_m

    return float(polygon_clearances_m(rect, boxes).min()) if len(boxes) else math.inf


def base_level_boxes(scene) -> np.ndarray:
    """Corners (``M x 4 x 2``) of every wall, furniture, table and obstacle
    box the base could touch: those starting below the base's platform
    (a table top above it is not in the way, its pedestal is)."""
    from reparto.framework.sim import youbot as yb

    top = yb.PLATFORM_TOP_Z_M
    boxes = [b for b in list(scene.static_boxes()) + list(scene.obstacles) if b.base_z_m < top]
    boxes += [ev.obstacle for ev in scene.events if ev.kind == "add_obstacle" and ev.obstacle.base_z_m < top]
    return np.array([b.corners_xy() for b in boxes], dtype=float).reshape(-1, 4, 2)


class SapienProbe:
    """Wraps a SimBackend: records ground-truth contact, the estimate's
    error while localized, the final true pose, and (given the scene's
    base-level boxes) the footprint's least clearance to them over the run."""

    def __init__(self, backend, boxes: np.ndarray | None = None):
        self.b, self.world, self.truth = backend, backend.world, backend.truth
        self.collided = False
        self.errors: list[float] = []
        self.final = None
        self.boxes = boxes
        self.footprint_xy_m = backend.world.robot().footprint_xy_m
        self.min_clearance_m = math.inf

    def step(self, dt):
        self.b.step(dt)
        self.collided |= bool(self.truth.in_collision())
        if self.boxes is not None:
            rect = footprint_corners(self.truth.robot_pose(), self.footprint_xy_m)
            self.min_clearance_m = min(self.min_clearance_m, rectangle_clearance_m(rect, self.boxes))
        est = py_trees_get("robot_pose_est")
        if est is not None and py_trees_get("localized") and py_trees_get("route") is not None:
            t = self.truth.robot_pose()
            self.errors.append(math.hypot(est.x - t.x, est.y - t.y))

    def close(self):
        self.final = self.truth.robot_pose()
        self.b.close()


def _sapien_global_trial(i: int) -> dict:
    from reparto.framework.scene import load_scene
    from reparto.framework.sim import make_backend

    scene = load_scene(ROOT / "scenes" / "office.yaml")
    probe = SapienProbe(make_backend(scene, seed=10_000 + i, start="random"))
    start = probe.truth.robot_pose()
    t0 = time.perf_counter()
    outcome, _ = run_mission(LOCALIZE % (2000, 20000, i), probe, seed=i, time_limit_s=61.0)
    wall = time.perf_counter() - t0
    est, t = py_trees_get("robot_pose_est"), probe.final
    good = (
        outcome.status == "SUCCESS"
        and est is not None
        and math.hypot(est.x - t.x, est.y - t.y) < 0.10
        and abs(wrap_angle(est.yaw - t.yaw)) < math.radians(5)
    )
    return {
        "ok": bool(good),
        "sim_s": outcome.sim_time_s,
        "wall_s": wall,
        "collided": probe.collided,
        "travel_m": math.hypot(t.x - start.x, t.y - start.y),
        "status": f"{outcome.status}: {outcome.reason}"[:100],
    }


def _sapien_route_trial(i: int) -> dict:
    from reparto.framework.scene import load_scene
    from reparto.framework.sim import make_backend

    scene = load_scene(ROOT / "scenes" / "office.yaml")
    site = scene.site_info()
    # the goal's own stream: seeded like the backend's, its first draw was
    # the start itself (half the routes went nowhere before issue 10)
    rng = np.random.default_rng([20_000 + i, 1])
    names = sorted(site.tables)
    g = site.tables[names[i % len(names)]].approach if i % 2 == 0 else random_free_pose(site, rng)
    probe = SapienProbe(make_backend(scene, seed=20_000 + i, start="random"), base_level_boxes(scene))
    s = probe.truth.robot_pose()  # known start: the mission is told it (local mode)
    t0 = time.perf_counter()
    outcome, _ = run_mission(NAVIGATE % (s.x, s.y, s.yaw, g.x, g.y, g.yaw), probe, seed=i, time_limit_s=150.0)
    wall = time.perf_counter() - t0
    t = probe.final
    est = py_trees_get("robot_pose_est")
    ok = (
        outcome.status == "SUCCESS"
        and math.hypot(t.x - g.x, t.y - g.y) < 0.05
        and abs(wrap_angle(t.yaw - g.yaw)) < math.radians(3)
        and not probe.collided
    )
    c, sn = math.cos(g.yaw), math.sin(g.yaw)
    return {
        "ok": bool(ok),
        "sim_s": outcome.sim_time_s,
        "wall_s": wall,
        "collided": probe.collided,
        "min_clearance_m": probe.min_clearance_m,
        "arrival_along_m": c * (t.x - g.x) + sn * (t.y - g.y) if outcome.status == "SUCCESS" else None,
        "arrival_across_m": -sn * (t.x - g.x) + c * (t.y - g.y) if outcome.status == "SUCCESS" else None,
        "estimate_along_m": c * (est.x - t.x) + sn * (est.y - t.y)
        if outcome.status == "SUCCESS" and est is not None
        else None,
        "err_mean": float(np.mean(probe.errors)) if probe.errors else None,
        "err_max": float(np.max(probe.errors)) if probe.errors else None,
        "status": f"{outcome.status}: {outcome.reason}"[:100],
    }


def _sapien_mission(args) -> dict:
    import tempfile

    from reparto.framework.launch import prepare
    from reparto.framework.log import McapRecorder

    name, seed = args
    run = prepare(ROOT / "missions" / name, seed=seed)
    mission, scene = run.mission, run.scene
    probe = SapienProbe(run.make_backend(warm_renderer=False))
    with tempfile.TemporaryDirectory() as tmp:
        rec = McapRecorder(str(Path(tmp) / "log.mcap"), {"seed": str(seed)}, site=probe.world.site())
        o = run.run(backend=probe, observers=[rec])
    goal = scene.site_info().tables[mission.blackboard["goal"]].approach
    t = probe.final
    arrived = (
        o.status == "SUCCESS"
        and math.hypot(t.x - goal.x, t.y - goal.y) < 0.05
        and abs(wrap_angle(t.yaw - goal.yaw)) < math.radians(3)
        and not probe.collided
    )
    return {"mission": name, "seed": seed, "ok": bool(arrived), "sim_s": o.sim_time_s, "wall_s": o.wall_time_s}


def _median_spread(values, digits: int = 4) -> dict:
    """Median and the 10th/90th percentiles, rounded."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if len(v) == 0:
        return {"median": None, "p10": None, "p90": None}
    return {
        "median": round(float(np.median(v)), digits),
        "p10": round(float(np.percentile(v, 10)), digits),
        "p90": round(float(np.percentile(v, 90)), digits),
    }


CONTACT_M = 1e-3
"""A clearance at or under this is contact: PhysX rests bodies in contact
a few micrometres apart, and the backend's ``in_collision`` counts contact
points separated by less than 1 mm."""


def route_grades(routes: list[dict]) -> dict:
    """Ground-truth grades of the SAPIEN routes: collision-free share (the
    footprint's least clearance to every base-level box over the run above
    :data:`CONTACT_M`, and no PhysX contact of the base),
    that clearance, and where the base stopped relative to the goal along
    and across its heading (successful routes)."""
    clear = [r["min_clearance_m"] for r in routes]
    free = [c > CONTACT_M and not r["collided"] for c, r in zip(clear, routes)]
    return {
        "collision_free_rate": round(sum(free) / len(routes), 3),
        "collision_free_routes": len(routes),
        "collision_free_world": "SAPIEN office (PhysX base), footprint rectangle against the scene's boxes",
        "min_clearance_m_sapien": _median_spread(clear),
        "min_clearance_m_worst_sapien": round(float(min(clear)), 4),
        "arrival_along_m_sapien": _median_spread([r["arrival_along_m"] for r in routes]),
        "arrival_across_m_sapien": _median_spread([r["arrival_across_m"] for r in routes]),
        "arrival_estimate_along_m_sapien": _median_spread([r["estimate_along_m"] for r in routes]),
    }


def sapien_routes(n: int) -> list[dict]:
    """``n`` SAPIEN route trials, two at a time in fresh worker processes."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(_sapien_route_trial, range(n)))


def sapien_route_figures(n: int) -> dict:
    """The SAPIEN routes' figures alone (``--only-routes``,
    ``--sapien-routes-only``): collision-free share, clearance, arrival."""
    t0 = time.perf_counter()
    routes = sapien_routes(n)
    return {
        **route_grades(routes),
        "arrival_success_rate_sapien": round(sum(r["ok"] for r in routes) / len(routes), 3),
        "arrival_trials_sapien": len(routes),
        "collisions_sapien": sum(r["collided"] for r in routes),
        "failures_sample_sapien": [r["status"] for r in routes if not r["ok"]][:5],
        "sapien_wall_s": round(time.perf_counter() - t0, 1),
    }


def sapien_global_figures(glob: list[dict]) -> dict:
    """The ``localization.*_sapien`` figures of SAPIEN global-localization trials (none: none)."""
    if not glob:
        return {}
    ok_g = [g for g in glob if g["ok"]]
    return {
        "global_success_rate_sapien": round(len(ok_g) / len(glob), 3),
        "global_trials_sapien": len(glob),
        "global_median_time_s_sapien": round(float(np.median([g["sim_s"] for g in ok_g])), 2) if ok_g else None,
        "global_median_displacement_m_sapien": round(float(np.median([g["travel_m"] for g in ok_g])), 3)
        if ok_g
        else None,
        "global_collisions_sapien": sum(g["collided"] for g in glob),
        "global_failures_sapien": [g["status"] for g in glob if not g["ok"]][:5],
    }


def sapien_global_trials(n: int) -> list[dict]:
    """``n`` SAPIEN global-localization trials, two at a time in fresh worker processes."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(_sapien_global_trial, range(n)))


def bench_sapien(n_global: int, n_routes: int, mission_seeds: int) -> dict:
    """SAPIEN figures, trials two at a time (one per core) in fresh worker
    processes; ``*_sapien`` keys so they are never confused with MapWorld's."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        glob = list(pool.map(_sapien_global_trial, range(n_global)))
        routes = list(pool.map(_sapien_route_trial, range(n_routes)))
    # mission speed: one at a time (nothing else running), logging on
    missions = []
    for name in ("navigate.yaml", "navigate_blocked.yaml", "navigate_kidnapped.yaml"):
        for seed in range(1, mission_seeds + 1) if name == "navigate.yaml" else (0,):
            with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
                missions.append(pool.submit(_sapien_mission, (name, seed)).result())
    errs_mean = [r["err_mean"] for r in routes if r["err_mean"] is not None]
    errs_max = [r["err_max"] for r in routes if r["err_max"] is not None]
    nav = [m for m in missions if m["mission"] == "navigate.yaml"]
    return {
        "localization": {
            **sapien_global_figures(glob),
            "track_err_mean_m_sapien": round(float(np.mean(errs_mean)), 4) if errs_mean else None,
            "track_err_max_m_sapien": round(float(np.max(errs_max)), 4) if errs_max else None,
        },
        "navigation": {
            "arrival_success_rate_sapien": round(sum(r["ok"] for r in routes) / len(routes), 3),
            "arrival_trials_sapien": len(routes),
            "collisions_sapien": sum(r["collided"] for r in routes),
            "failures_sample_sapien": [r["status"] for r in routes if not r["ok"]][:5],
            "navigate_rtf_sapien": round(sum(m["sim_s"] for m in nav) / sum(m["wall_s"] for m in nav), 1),
            "navigate_rtf_min_sapien": round(min(m["sim_s"] / m["wall_s"] for m in nav), 1),
            "navigate_seeds_sapien": len(nav),
            "navigate_success_sapien": sum(m["ok"] for m in nav),
            "blocked_mission_ok_sapien": next(m["ok"] for m in missions if m["mission"] == "navigate_blocked.yaml"),
            "kidnapped_mission_ok_sapien": next(m["ok"] for m in missions if m["mission"] == "navigate_kidnapped.yaml"),
            "missions_rtf_sapien": {
                f"{m['mission']}:{m['seed']}": round(m["sim_s"] / m["wall_s"], 1) for m in missions
            },
            **route_grades(routes),
        },
        "_sapien_wall_s": round(time.perf_counter() - t0, 1),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="few repetitions and trials (smoke run)")
    ap.add_argument("--no-sapien", action="store_true", help="skip the SAPIEN trials")
    ap.add_argument(
        "--routes",
        type=int,
        default=None,
        metavar="N",
        help="SAPIEN routes (arrival and collision-free figures; default 100, --quick 6)",
    )
    ap.add_argument(
        "--only-routes",
        action="store_true",
        help="only the first-hop figure and the SAPIEN routes (with --routes 8: a few minutes)",
    )
    ap.add_argument(
        "--sapien-routes-only",
        action="store_true",
        help="every MapWorld figure, and of the SAPIEN ones only the routes' (no global trials, no missions)",
    )
    ap.add_argument(
        "--global-trials",
        type=int,
        default=None,
        metavar="N",
        help="SAPIEN global-localization trials (default 100, --quick 6; with --sapien-routes-only 0: "
        "'--sapien-routes-only --global-trials 20' adds them)",
    )
    ap.add_argument(
        "--speed",
        action="store_true",
        help="only the speed figures (mcl.*, plan.*: a few minutes; with --quick, a smoke run)",
    )
    args = ap.parse_args(argv)
    if args.routes is not None and args.routes < 1:
        ap.error("--routes must be at least 1")
    if args.global_trials is not None and (args.global_trials < 0 or args.no_sapien or args.only_routes or args.speed):
        ap.error("--global-trials takes N >= 0, and runs SAPIEN: not with --no-sapien, --only-routes or --speed")
    if args.no_sapien and (args.only_routes or args.sapien_routes_only):
        ap.error("--no-sapien skips the SAPIEN routes that --only-routes / --sapien-routes-only measure")
    if args.speed and (args.only_routes or args.sapien_routes_only):
        ap.error("--speed measures no routes: leave out --only-routes / --sapien-routes-only")
    n_routes = args.routes if args.routes is not None else (6 if args.quick else 100)
    site, robot = office()
    if args.only_routes:
        result = {"navigation": {**bench_first_hop(site, robot, 1000), **sapien_route_figures(n_routes)}}
        json.dump(result, sys.stdout)
        print()
        return 0
    result = {"mcl": bench_mcl(site, args.quick), "plan": bench_plan(site, robot, args.quick)}
    if args.speed:
        json.dump(result, sys.stdout)
        print()
        return 0
    g_trials = 10 if args.quick else 100
    t0 = time.perf_counter()
    result["localization"] = bench_global(site, robot, g_trials, 2000, 20000)
    result["localization"]["global_bench_wall_s"] = round(time.perf_counter() - t0, 1)
    t0 = time.perf_counter()
    track = bench_routes(site, robot, 5 if args.quick else 20, seed=7)
    result["localization"]["track_err_mean_m"] = round(float(np.mean(track["errors"])), 4) if track["errors"] else None
    result["localization"]["track_err_max_m"] = round(float(np.max(track["errors"])), 4) if track["errors"] else None
    result["localization"]["track_routes"] = track["trials"]
    nav = bench_routes(site, robot, 10 if args.quick else 50, seed=11)
    result["navigation"] = {
        "arrival_success_rate": nav["arrived"] / nav["trials"],
        "arrival_trials": nav["trials"],
        "collisions": nav["collisions"],
        "failures_sample": nav["failures"],
        "world": "MapWorld (kinematic base, laser ray-cast on the map)",
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    result["navigation"].update(bench_first_hop(site, robot, 1000))
    if args.sapien_routes_only:
        result["navigation"].update(sapien_route_figures(n_routes))
        if args.global_trials:
            t0 = time.perf_counter()
            result["localization"].update(sapien_global_figures(sapien_global_trials(args.global_trials)))
            result["localization"]["global_sapien_wall_s"] = round(time.perf_counter() - t0, 1)
    elif not args.no_sapien:
        n_global = args.global_trials if args.global_trials is not None else (6 if args.quick else 100)
        sap = bench_sapien(n_global, n_routes, 2 if args.quick else 5)
        result["localization"].update(sap["localization"])
        result["navigation"].update(sap["navigation"])
        result["navigation"]["sapien_wall_s"] = sap["_sapien_wall_s"]
    json.dump(result, sys.stdout)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
