"""A* on the grid: optimal against Dijkstra, inflation keeps clearance,
shortcuts keep line of sight, failures carry their reason."""

import math
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from reparto.framework.world import OccupancyMap, Pose2D
from reparto.skills.lib import grid_planner as gp

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
import _planner_baselines as bl  # noqa: E402


def random_grid(seed: int, shape=(40, 50), density=0.3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.random(shape) < density


@pytest.mark.parametrize("seed", range(12))
def test_astar_cost_equals_dijkstra_on_random_grids(seed):
    blocked = random_grid(seed)
    rng = np.random.default_rng(100 + seed)
    free = np.argwhere(~blocked)
    graph = bl.networkx_pixel_graph(blocked)
    checked = 0
    for _ in range(10):
        s, g = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
        path, cost = gp.astar(blocked, s, g)
        try:
            ref = nx.dijkstra_path_length(graph, s, g, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            assert len(path) == 0 and math.isinf(cost)
            continue
        checked += 1
        assert abs(cost - ref) < 1e-6
        assert abs(gp.path_cost_cells(path) - cost) < 1e-6
        assert tuple(path[0]) == s and tuple(path[-1]) == g
        steps = np.abs(np.diff(path, axis=0))
        assert steps.max() <= 1 and (steps.sum(axis=1) >= 1).all()
        assert not blocked[path[:, 0], path[:, 1]].any()
    assert checked > 0


def test_networkx_baseline_matches():
    blocked = random_grid(3, density=0.2)
    free = np.argwhere(~blocked)
    s, g = tuple(map(int, free[0])), tuple(map(int, free[-1]))
    path, cost = gp.astar(blocked, s, g)
    _, ref = bl.networkx_pixel_graph_plan(bl.networkx_pixel_graph(blocked), s, g)
    assert abs(cost - ref) < 1e-6


def test_inflation_keeps_clearance():
    occ = random_grid(7, density=0.03)
    blocked = gp.inflate(occ, 4.5)
    obst = np.argwhere(occ)
    for r, c in np.argwhere(~blocked)[::7]:
        assert np.hypot(*(obst - (r, c)).T).min() > 4.5
    # and it blocks only what is needed: a cell at 5 cells from the only obstacle is free
    one = np.zeros((21, 21), bool)
    one[10, 10] = True
    b = gp.inflate(one, 4.5)
    assert b[10, 14] and not b[10, 15] and not b[14, 14] and b[13, 13]


def test_shortcut_keeps_line_of_sight_and_shortens():
    blocked = random_grid(11, density=0.15)
    free = np.argwhere(~blocked)
    path, cost = gp.astar(blocked, tuple(free[0]), tuple(free[-1]))
    assert len(path) > 0
    short = gp.shortcut(blocked, path)
    assert (short[0] == path[0]).all() and (short[-1] == path[-1]).all()
    assert len(short) < len(path)
    assert gp.path_cost_cells(short) <= cost + 1e-9
    for a, b in zip(short, short[1:]):
        assert gp.line_of_sight(blocked, a, b)


def test_line_of_sight_blocked_and_corner():
    g = np.zeros((10, 10), bool)
    g[5, :] = True
    assert not gp.line_of_sight(g, (0, 0), (9, 9))
    assert gp.line_of_sight(g, (0, 0), (4, 9))
    c = np.zeros((3, 3), bool)
    c[0, 1] = True  # a diagonal through a blocked corner
    assert not gp.line_of_sight(c, (0, 0), (1, 1))


def room_map() -> OccupancyMap:
    occ = np.zeros((80, 100), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:60, 50:52] = True  # a wall with a 1 m opening at the top
    return OccupancyMap(occ, 0.05, Pose2D(0.0, 0.0, 0.0))


def test_plan_in_metres_routes_around_wall_with_clearance():
    m = room_map()
    planner = gp.GridPlanner(m, radius_m=0.35)
    res = planner.plan(Pose2D(1.0, 1.0, 0.0), Pose2D(4.0, 1.0, math.pi / 2))
    assert res.reason is None
    route = res.route
    assert route[0] == Pose2D(1.0, 1.0, 0.0) and route[-1] == Pose2D(4.0, 1.0, math.pi / 2)
    # passes the opening (y > 3 m) and never comes closer than 0.35 m to a wall cell
    pts = np.array([(p.x, p.y) for p in route])
    assert pts[:, 1].max() > 3.0
    obst_xy = np.column_stack(m.cell_to_world(*np.nonzero(m.occupied)))
    for a, b in zip(pts, pts[1:]):
        for t in np.linspace(0, 1, 50):
            q = a + t * (b - a)
            d = np.hypot(*(obst_xy - q).T).min()
            assert d > 0.35 - 0.5 * 0.05 * math.sqrt(2) - 1e-9
    assert res.cost_m <= res.grid_cost_m + 2 * 0.05 * math.sqrt(2)


def test_plan_failures_have_reasons():
    m = room_map()
    planner = gp.GridPlanner(m, radius_m=0.35)
    assert planner.plan(Pose2D(2.5, 1.0, 0), Pose2D(4.0, 1.0, 0)).reason == "start_in_obstacle"
    assert planner.plan(Pose2D(-3.0, 1.0, 0), Pose2D(4.0, 1.0, 0)).reason == "start_in_obstacle"
    assert planner.plan(Pose2D(1.0, 1.0, 0), Pose2D(2.55, 1.0, 0)).reason == "no_path"
    # close the opening: no path
    planner.add_obstacles(np.column_stack([np.full(40, 2.55), np.linspace(2.9, 4.0, 40)]))
    assert planner.plan(Pose2D(1.0, 1.0, 0), Pose2D(4.0, 1.0, 0)).reason == "no_path"


def test_added_obstacle_makes_replan_go_around():
    m = room_map()
    planner = gp.GridPlanner(m, radius_m=0.3)
    start, goal = Pose2D(0.5, 3.5, 0), Pose2D(1.8, 0.5, 0)
    first = planner.plan(start, goal)
    assert first.reason is None
    # a box on the straight line
    xs, ys = np.meshgrid(np.linspace(0.9, 1.5, 13), np.linspace(1.7, 2.3, 13))
    assert planner.add_obstacles(np.column_stack([xs.ravel(), ys.ravel()])) > 0
    second = planner.plan(start, goal)
    assert second.reason is None and second.cost_m > first.cost_m
    for a, b in zip(second.route, second.route[1:]):
        assert (
            gp.line_of_sight(planner.blocked, planner.cell_of(a.x, a.y), planner.cell_of(b.x, b.y))
            or a is second.route[0]
            or b is second.route[-1]
        )


def test_start_inside_inflation_band_is_snapped():
    m = room_map()
    planner = gp.GridPlanner(m, radius_m=0.4, contact_radius_m=0.15)
    start = Pose2D(2.25, 1.0, 0.0)  # 0.25 m from the wall: inside the 0.4 m band
    res = planner.plan(start, Pose2D(1.0, 3.0, 0.0))
    assert res.reason is None and res.route[0] == start


@pytest.mark.parametrize("seed", range(4))
def test_astar_with_cell_costs_equals_dijkstra(seed):
    blocked = random_grid(seed, density=0.2)
    rng = np.random.default_rng(200 + seed)
    extra = np.where(rng.random(blocked.shape) < 0.3, rng.uniform(0.5, 5.0, blocked.shape), 0.0)
    g = nx.DiGraph()
    rows, cols = blocked.shape
    for r, c in np.argwhere(~blocked):
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nr, nc = r + dr, c + dc
                if (dr or dc) and 0 <= nr < rows and 0 <= nc < cols and not blocked[nr, nc]:
                    if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                        continue
                    g.add_edge((r, c), (nr, nc), weight=math.hypot(dr, dc) * (1.0 + extra[nr, nc]))
    free = np.argwhere(~blocked)
    checked = 0
    for _ in range(8):
        s, t = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
        path, cost = gp.astar(blocked, s, t, extra)
        try:
            ref = nx.dijkstra_path_length(g, s, t, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            assert len(path) == 0
            continue
        checked += 1
        assert abs(cost - ref) < 1e-6
    assert checked > 0


def test_narrow_passage_is_used_only_when_needed():
    # a 2 m wide corridor (rows 20..59) with a box leaving a 0.7 m gap
    occ = np.zeros((80, 200), bool)
    occ[:20, :] = occ[60:, :] = True
    occ[20:46, 95:105] = True  # the box: the gap is rows 46..59 = 0.70 m
    m = OccupancyMap(occ, 0.05, Pose2D(0.0, 0.0, 0.0))
    start, goal = Pose2D(1.0, 2.0, 0.0), Pose2D(9.0, 2.0, 0.0)
    wide = gp.GridPlanner(m, 0.40)
    assert wide.plan(start, goal).reason == "no_path"
    narrow = gp.GridPlanner(m, 0.40, narrow_radius_m=0.25)
    res = narrow.plan(start, goal)
    assert res.reason is None
    # every point of the route keeps the narrow clearance from the box and walls
    obst = np.argwhere(occ)
    ox, oy = m.cell_to_world(obst[:, 0], obst[:, 1])
    for a, b in zip(res.route, res.route[1:]):
        for t in np.linspace(0, 1, 30):
            x, y = a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)
            assert np.hypot(ox - x, oy - y).min() > 0.25 - 1e-9
    # without the box the narrow planner keeps the full clearance everywhere
    occ2 = occ.copy()
    occ2[20:46, 95:105] = False
    free_route = gp.GridPlanner(OccupancyMap(occ2, 0.05, m.origin), 0.40, narrow_radius_m=0.25).plan(start, goal)
    assert all(abs(p.y - 2.0) < 0.6 - 0.40 + 1e-9 for p in free_route.route)


def test_set_obstacles_follows_the_blackboard_list_and_clearing_restores_the_route():
    occ = np.zeros((40, 60), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    m = OccupancyMap(occ, 0.05, Pose2D(0.0, 0.0, 0.0))
    planner = gp.GridPlanner(m, 0.15)
    start, goal = Pose2D(0.5, 1.0, 0.0), Pose2D(2.5, 1.0, 0.0)
    free = planner.plan(start, goal)
    assert free.reason is None
    wall = [(1.5, y) for y in np.arange(0.0, 2.0, 0.025)]  # a full-height wall across the room
    assert planner.set_obstacles(wall) > 0
    assert planner.plan(start, goal).reason == "no_path"
    assert planner.set_obstacles([]) == 0 and planner.unmapped_cells == 0
    again = planner.plan(start, goal)
    assert again.reason is None and abs(again.cost_m - free.cost_m) < 1e-9


def test_no_sub_cell_first_hop_from_random_starts():
    # issue 10: the cell path starts at a cell centre, up to half a diagonal
    # from a continuous start pose; that hop must not be a waypoint
    m = room_map()
    planner = gp.GridPlanner(m, radius_m=0.35, contact_radius_m=0.2)
    rng = np.random.default_rng(5)
    goal = Pose2D(4.0, 1.0, math.pi / 2)
    planned = 0
    for _ in range(200):
        start = Pose2D(
            float(rng.uniform(0.3, 2.2)), float(rng.uniform(0.3, 3.7)), float(rng.uniform(-math.pi, math.pi))
        )
        res = planner.plan(start, goal)
        if res.reason is not None:
            continue
        planned += 1
        a, b = res.route[0], res.route[1]
        assert math.hypot(b.x - a.x, b.y - a.y) >= m.resolution_m, (start, res.route[:3])
        c, d = res.route[-2], res.route[-1]
        assert math.hypot(d.x - c.x, d.y - c.y) >= m.resolution_m
    assert planned > 150


def test_drop_sub_cell_ends():
    clear = lambda p, q: True  # noqa: E731
    mid = [(0.02, 0.01), (1.0, 0.0), (2.0, 0.0), (2.97, 0.0)]
    assert gp.drop_sub_cell_ends((0.0, 0.0), mid, (3.0, 0.0), 0.05, clear) == [(1.0, 0.0), (2.0, 0.0)]
    # repeatedly, down to no waypoint at all
    assert gp.drop_sub_cell_ends((0.0, 0.0), [(0.01, 0.0), (0.03, 0.0)], (0.04, 0.0), 0.05, clear) == []
    # kept when the straight leg replacing the hop is not clear
    assert gp.drop_sub_cell_ends((0.0, 0.0), mid, (3.0, 0.0), 0.05, lambda p, q: False) == mid
    # far enough: kept
    assert gp.drop_sub_cell_ends((0.0, 0.0), [(0.06, 0.0)], (1.0, 0.0), 0.05, clear) == [(0.06, 0.0)]


def test_warm_up_leaves_a_plan_no_kernel_to_load():
    from numba_warm import kernels_before_and_after

    run = """
    import math
    import numpy as np
    from reparto.framework.world import OccupancyMap, Pose2D
    occ = np.zeros((120, 150), bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    occ[50:54, 0:100] = True
    occ[80:90, 110:115] = True
    m = OccupancyMap(occ, 0.05, Pose2D(-1.0, -1.0, 0.0))
    for narrow in (None, 0.2):
        p = mod.GridPlanner(m, 0.35, 0.2, narrow_radius_m=narrow)
        for goal in (Pose2D(5.0, 4.0, 1.0), Pose2D(0.5, 3.5, -2.0), Pose2D(-0.5, 1.1, math.pi)):
            assert p.plan(Pose2D(0.0, 0.0, 0.3), goal).reason is None
        p.set_obstacles(np.array([[3.0, 3.0]]))
        p.plan(Pose2D(0.0, 0.0, 0.3), Pose2D(5.0, 4.0, 1.0))
    """
    k = kernels_before_and_after("reparto.skills.lib.grid_planner", run)
    used = {name for name, sigs in k["after"].items() if sigs}
    assert {"_astar", "_segment_clear", "_shortcut_keep"} <= used
    assert {name: sigs for name, sigs in k["after"].items() if sigs != k["before"].get(name)} == {}
