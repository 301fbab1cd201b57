"""Localization next to an obstacle the map lacks (a crate in a corridor):
the filter uses the obstacle points the robot recorded."""

import math

import numpy as np
from reparto.framework.world import BodyTwist, LaserScan, OccupancyMap, Odometry, Pose2D
from reparto.skills.lib import mcl
from reparto.skills.localize_global import PoseEstimator

ANGLES = np.linspace(-2 * np.pi / 3, 2 * np.pi / 3, 240)
LASER = Pose2D(0.0, 0.0, 0.0)
RES_M = 0.05
ORIGIN = Pose2D(0.0, 0.0, 0.0)
CRATE = (4.8, 5.2, 0.35, 0.75)  # x0, x1, y0, y1 (m): against nothing, in the corridor


def corridor() -> OccupancyMap:
    """A 10 m x 1.6 m corridor (walls at y = 0.1 and 1.5 m) with two door
    jambs, so the position along it is observable."""
    occ = np.zeros((32, 200), bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    occ[2:8, 60:62] = True
    occ[24:30, 140:142] = True
    return OccupancyMap(occ, RES_M, ORIGIN)


def with_crate(m: OccupancyMap) -> OccupancyMap:
    """The world as it is: the map plus the crate."""
    occ = m.occupied.copy()
    x0, x1, y0, y1 = CRATE
    occ[round(y0 / RES_M) : round(y1 / RES_M), round(x0 / RES_M) : round(x1 / RES_M)] = True
    return OccupancyMap(occ, RES_M, ORIGIN)


def crate_face_west() -> np.ndarray:
    """What follow_path records on the way: the face it drove toward."""
    x0, _, y0, y1 = CRATE
    ys = np.arange(y0 + 0.5 * RES_M, y1, RES_M)
    return np.column_stack([np.full(len(ys), x0 + 0.5 * RES_M), ys])


def endpoints(world: OccupancyMap, pose: Pose2D, rng, beams=60, noise=0.01):
    r = mcl.simulate_scan(world, pose, ANGLES, 5.0) + rng.normal(0, noise, len(ANGLES))
    sel = mcl.select_beams(len(ANGLES), beams)
    return mcl.scan_endpoints_base(r[sel], ANGLES[sel], LASER, 0.05, 5.0)


def test_recorded_points_become_occupied_cells_and_a_distance_grid():
    m = corridor()
    pts = np.array([[5.01, 0.52], [5.02, 0.53], [-3.0, 0.5]])  # two in one cell, one off the map
    occ = mcl.occupancy_with_points(m, pts)
    assert occ.occupied.sum() == m.occupied.sum() + 1 and occ.occupied[10, 100]
    assert not m.occupied[10, 100]  # the map itself is not touched
    d = mcl.distance_to_points_m(m, pts)
    assert d[10, 100] == 0.0 and math.isclose(float(d[10, 104]), 4 * RES_M, rel_tol=1e-5)
    assert np.isinf(mcl.distance_to_points_m(m, np.zeros((0, 2)))).all()


def test_the_filter_field_follows_the_recorded_obstacles():
    m = corridor()
    pf = mcl.ParticleFilter(m, mcl.MCLConfig(particles=200), seed=0)
    base = pf.field
    face = crate_face_west()
    assert pf.set_known_obstacles(face) and pf.field is not base and pf.near_known_m is not None
    assert not pf.set_known_obstacles(face.copy())  # the same points: nothing rebuilt
    r, c = m.world_to_cell(face[:, 0], face[:, 1])
    assert pf.field.map.occupied[r, c].all()
    assert pf.set_known_obstacles(None) and pf.field is base and pf.near_known_m is None


def test_beams_on_the_unrecorded_faces_are_the_occluded_ones():
    m = corridor()
    truth = Pose2D(5.0, 1.12, 0.0)  # in the gap beside the crate, looking along the corridor
    bx, by = endpoints(with_crate(m), truth, np.random.default_rng(0), beams=240, noise=0.0)
    pf = mcl.ParticleFilter(m, mcl.MCLConfig(particles=200), seed=0)
    pf.set_known_obstacles(crate_face_west())
    occluded = mcl.occluded_beams(pf.near_known_m, pf.field, truth, bx, by, 0.6, 0.1)
    wx = truth.x + bx * math.cos(truth.yaw) - by * math.sin(truth.yaw)
    wy = truth.y + bx * math.sin(truth.yaw) + by * math.cos(truth.yaw)
    x0, x1, y0, y1 = CRATE
    on_north_face = (np.abs(wy - y1) < 0.03) & (wx > x0 + 0.15) & (wx < x1)
    on_walls = (wy > 1.45) | (wy < 0.15)
    assert on_north_face.sum() >= 5 and occluded[on_north_face].all()
    assert not occluded[on_walls].any()


class CorridorWorld:
    """What PoseEstimator reads of a World: odometry (exact here) and the
    laser, whose scans see the crate the map lacks."""

    def __init__(self, world: OccupancyMap, pose: Pose2D, seed: int):
        self.world, self.truth, self.t = world, pose, 0.0
        self.start = pose
        self.rng = np.random.default_rng(seed)

    def move(self, step: Pose2D) -> None:
        self.truth = self.truth.compose(step)
        self.t += 0.1

    def odometry(self) -> Odometry:
        return Odometry(self.t, self.start.inverse().compose(self.truth), BodyTwist())

    def laser_scan(self) -> LaserScan:
        r = mcl.simulate_scan(self.world, self.truth, ANGLES, 5.0) + self.rng.normal(0, 0.01, len(ANGLES))
        step = float(ANGLES[1] - ANGLES[0])
        return LaserScan(self.t, float(ANGLES[0]), step, 0.05, 5.0, r, LASER)


def track_beside_the_crate(known: np.ndarray | None, seed: int) -> tuple[float, float, float]:
    """The estimator while the robot drives east through the gap beside the
    crate and stops there, knowing of the crate only ``known`` (what was
    recorded on the way; the scans see the whole of it): the worst position
    error (m), the largest fraction of particles augmented MCL injected, and
    the smallest weight of the main cluster."""
    m = corridor()
    sim = CorridorWorld(with_crate(m), Pose2D(3.6, 1.12, 0.0), seed)
    pf = mcl.ParticleFilter(m, mcl.MCLConfig(particles=2000), seed=seed)
    pf.init_local(sim.truth, 0.03, 0.03)
    est = PoseEstimator(sim, pf, beams=60)
    est.known = lambda: known
    worst, injected, cluster = 0.0, 0.0, 1.0
    for k in range(60):
        sim.move(Pose2D(0.05 if k < 30 else 0.0, 0.0, 0.0))
        assert est.step()
        p = est.pose()
        worst = max(worst, math.hypot(p.x - sim.truth.x, p.y - sim.truth.y))
        injected = max(injected, pf.inject_fraction())
        cluster = min(cluster, pf.cluster_weight())
    return worst, injected, cluster


def test_a_scan_blocked_by_a_recorded_crate_does_not_pull_the_estimate():
    for seed in range(3):
        # the crate unknown: the beams it stops score as misses, augmented
        # MCL takes the drop for a kidnapping and scatters the cloud (how
        # office_blocked's deliveries got lost)
        _, injected, cluster = track_beside_the_crate(None, seed)
        assert injected > 0.05 and cluster < 0.95
        # its recorded face known: the estimate stays put, nothing injected
        worst, injected, cluster = track_beside_the_crate(crate_face_west(), seed)
        assert worst < 0.06 and injected < 0.01 and cluster > 0.99, (seed, worst, injected, cluster)


def test_the_estimator_leaves_out_occluded_beams_only_while_they_are_few_and_it_tracks():
    m = corridor()
    pose = Pose2D(5.0, 1.12, 0.0)
    sim = CorridorWorld(with_crate(m), pose, 0)
    pf = mcl.ParticleFilter(m, mcl.MCLConfig(particles=500), seed=0)
    pf.init_local(pose, 0.01, 0.01)
    est = PoseEstimator(sim, pf, beams=60)
    pf.set_known_obstacles(crate_face_west())
    est.T_world_odom = pose  # odometry at the origin: the predicted pose is `pose`
    odom = Pose2D(0.0, 0.0, 0.0)
    # world endpoints: on the crate's unrecorded north face, and on the north wall
    face = np.column_stack([np.linspace(5.0, 5.15, 4), np.full(4, 0.76)])
    wall = np.column_stack([np.linspace(4.0, 6.0, 8), np.full(8, 1.5)])

    def base(points):
        return points[:, 0] - pose.x, points[:, 1] - pose.y  # yaw 0

    bx, by = base(np.vstack([face, wall]))
    keep = est.explained_beams(odom, bx, by)
    assert keep is not None and list(keep) == [False] * 4 + [True] * 8
    bx, by = base(np.vstack([face, face, face, wall[:2]]))  # most of the scan unexplained: the pose is the suspect
    assert est.explained_beams(odom, bx, by) is None
    pf.init_local(pose, 1.0, 1.0)  # a spread cloud: no pose to judge the beams from
    assert est.explained_beams(odom, *base(np.vstack([face, wall]))) is None
