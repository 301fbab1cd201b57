"""Monte Carlo localization on synthetic maps and scans."""

import math

import numpy as np
import pytest
from reparto.framework.world import OccupancyMap, Pose2D
from reparto.skills.lib import mcl

ANGLES = np.linspace(-2 * np.pi / 3, 2 * np.pi / 3, 240)
LASER = Pose2D(0.0, 0.0, 0.0)


def asymmetric_map() -> OccupancyMap:
    occ = np.zeros((160, 200), bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    occ[60:64, 0:120] = True
    occ[60:64, 150:200] = True
    occ[100:130, 40:60] = True
    occ[20:35, 140:170] = True
    occ[110:160, 130:134] = True
    return OccupancyMap(occ, 0.05, Pose2D(-5.0, -4.0, 0.0))


def endpoints(m, pose, rng, beams=60, noise=0.01):
    r = mcl.simulate_scan(m, pose, ANGLES, 5.0) + rng.normal(0, noise, len(ANGLES))
    sel = mcl.select_beams(len(ANGLES), beams)
    return mcl.scan_endpoints_base(r[sel], ANGLES[sel], LASER, 0.05, 5.0)


def pose_error(est: Pose2D, truth: Pose2D) -> tuple[float, float]:
    return math.hypot(est.x - truth.x, est.y - truth.y), abs(mcl.wrap(np.array(est.yaw - truth.yaw)))


def test_low_variance_resampling_is_proportional():
    rng = np.random.default_rng(0)
    w = np.array([0.1, 0.6, 0.0, 0.3])
    idx = mcl.low_variance_resample(w, 1000, rng)
    counts = np.bincount(idx, minlength=4)
    assert counts[2] == 0
    assert np.allclose(counts / 1000, w, atol=0.0011)


def test_likelihood_peaks_at_truth_and_numba_matches_numpy():
    m = asymmetric_map()
    field = mcl.LikelihoodField(m)
    truth = Pose2D(1.0, 1.0, 0.3)
    bx, by = endpoints(m, truth, np.random.default_rng(0), noise=0.0)
    rng = np.random.default_rng(1)
    others = np.column_stack(
        [truth.x + rng.normal(0, 0.3, 500), truth.y + rng.normal(0, 0.3, 500), truth.yaw + rng.normal(0, 0.3, 500)]
    )
    parts = np.vstack([[truth.x, truth.y, truth.yaw], others])
    ll = field.loglik(parts, bx, by, 0.05)
    assert np.allclose(ll, field.loglik_numpy(parts, bx, by, 0.05))
    far = np.hypot(others[:, 0] - truth.x, others[:, 1] - truth.y) > 0.1
    assert ll[0] > ll[1:][far].max()


def test_motion_model_moves_particles_in_their_own_frame():
    m = asymmetric_map()
    pf = mcl.ParticleFilter(m, mcl.MCLConfig(particles=2000), seed=3)
    pf.init_local(Pose2D(0.0, 0.0, math.pi / 2), std_xy_m=1e-9, std_yaw_rad=1e-9)
    pf.predict(np.array([1.0, 0.0, 0.0]))  # 1 m forward while facing +y
    mean = pf.particles.mean(axis=0)
    assert abs(mean[0]) < 0.01 and abs(mean[1] - 1.0) < 0.01
    std = pf.particles.std(axis=0)
    assert 0.02 < std[0] < 0.1 and 0.02 < std[1] < 0.1  # alpha_trans = 0.05 per metre


def test_relative_motion_round_trip():
    a, b = Pose2D(1.0, 2.0, 0.5), Pose2D(1.5, 1.0, -2.9)
    d = mcl.relative_motion(a, b)
    c = a.compose(Pose2D(*d))
    assert math.isclose(c.x, b.x, abs_tol=1e-12) and math.isclose(c.y, b.y, abs_tol=1e-12)
    assert abs(mcl.wrap(np.array(c.yaw - b.yaw))) < 1e-12


@pytest.mark.parametrize("seed", range(6))
def test_global_localization_converges_on_asymmetric_map(seed):
    m = asymmetric_map()
    rng = np.random.default_rng(seed)
    free = mcl.free_cells_world(m, 0.35)
    xy = free[rng.integers(len(free))]
    truth = Pose2D(float(xy[0]), float(xy[1]), float(rng.uniform(-np.pi, np.pi)))
    pf = mcl.ParticleFilter(m, mcl.MCLConfig(particles=2000, particles_spread=20000), seed=seed)
    pf.init_global(20000)
    for _ in range(150):  # rotating in place, one scan per 0.05 rad
        truth = truth.compose(Pose2D(0, 0, 0.05))
        pf.predict(np.array([0.0, 0.0, 0.05]) + rng.normal(0, 0.002, 3))
        pf.correct(*endpoints(m, truth, rng))
        if pf.converged():
            break
    assert pf.converged()
    e_xy, e_yaw = pose_error(pf.estimate()[0], truth)
    assert e_xy < 0.1 and e_yaw < math.radians(5)


def test_tracking_and_recovery_from_kidnapping():
    m = asymmetric_map()
    rng = np.random.default_rng(5)
    truth = Pose2D(-1.0, 0.5, 0.0)
    pf = mcl.ParticleFilter(m, mcl.MCLConfig(particles=1500), seed=5)
    pf.init_local(truth, 0.1, 0.1)
    step = Pose2D(0.05, 0.0, 0.02)
    for _ in range(50):
        truth = truth.compose(step)
        pf.predict(np.array([step.x, step.y, step.yaw]) * (1 + rng.normal(0, 0.05)))
        pf.correct(*endpoints(m, truth, rng))
    e_xy, e_yaw = pose_error(pf.estimate()[0], truth)
    assert e_xy < 0.05 and e_yaw < math.radians(3)
    # kidnap: move the robot to the other side of the map without telling the filter
    truth = Pose2D(2.5, 2.0, 2.0)
    recovered = False
    for _ in range(400):
        truth = truth.compose(Pose2D(0.0, 0.0, 0.05))
        pf.predict(np.array([0.0, 0.0, 0.05]))
        pf.correct(*endpoints(m, truth, rng))
        e_xy, e_yaw = pose_error(pf.estimate()[0], truth)
        if e_xy < 0.1 and e_yaw < math.radians(5) and pf.converged():
            recovered = True
            break
    assert recovered, "augmented MCL did not recover from the kidnapping"


def test_seeded_injection_fits_scan_better_than_uniform():
    m = asymmetric_map()
    rng = np.random.default_rng(2)
    bx, by = endpoints(m, Pose2D(0.0, 2.0, 1.0), rng)
    pf = mcl.ParticleFilter(m, seed=2)
    seeded = pf.seeded_poses(300, bx, by, 0.25)
    uniform = pf.uniform_poses(300)
    f = pf.field
    assert f.loglik(seeded, bx, by, 0.25).mean() > f.loglik(uniform, bx, by, 0.25).mean() + 5.0


def test_compiled_cloud_statistics_match_numpy():
    m = asymmetric_map()
    pf = mcl.ParticleFilter(m, seed=4)
    rng = np.random.default_rng(4)
    # two modes: most weight around (1, 1, 0.5), a lighter one elsewhere
    a = np.column_stack(
        [1.0 + rng.normal(0, 0.05, 3000), 1.0 + rng.normal(0, 0.05, 3000), 0.5 + rng.normal(0, 0.05, 3000)]
    )
    b = np.column_stack([-3.0 + rng.normal(0, 0.05, 1000), 2.0 + rng.normal(0, 0.05, 1000), rng.normal(0, 0.05, 1000)])
    pf.particles = np.vstack([a, b])
    pf.weights = np.concatenate([np.full(3000, 0.8 / 3000), np.full(1000, 0.2 / 1000)])
    pf._changed()
    w = pf.weights
    sx = math.sqrt(w @ (pf.particles[:, 0] - w @ pf.particles[:, 0]) ** 2)
    sy = math.sqrt(w @ (pf.particles[:, 1] - w @ pf.particles[:, 1]) ** 2)
    sxy, syaw = pf.spread()
    assert math.isclose(sxy, math.hypot(sx, sy), rel_tol=1e-9)
    assert math.isclose(syaw, mcl.circular_std(pf.particles[:, 2], w), rel_tol=1e-9)
    # the histogram median (2 cm bins) agrees with the sorted weighted median to a bin
    x = np.ascontiguousarray(pf.particles[:, 0])
    assert abs(mcl._hist_median(x, w, m.origin.x, 0.02, 600) - mcl.weighted_median(x, w)) <= 0.02
    sel = pf.main_cluster()
    assert sel[:3000].mean() > 0.99 and not sel[3000:].any()
    est, cov = pf.estimate()
    ref_mean, ref_cov = mcl.pose_mean_cov(pf.particles[sel], w[sel])
    assert np.allclose([est.x, est.y, est.yaw], ref_mean, atol=1e-12) and np.allclose(cov, ref_cov, atol=1e-12)
    assert math.isclose(pf.cluster_weight(), float(w[sel].sum()), rel_tol=1e-9)


def test_systematic_resampling_matches_searchsorted():
    rng = np.random.default_rng(9)
    w = rng.random(500)
    w /= w.sum()
    idx = mcl.low_variance_resample(w, 700, np.random.default_rng(3))
    u0 = np.random.default_rng(3).random()
    c = np.cumsum(w)
    c /= c[-1]
    assert np.array_equal(idx, np.searchsorted(c, (u0 + np.arange(700)) / 700, side="left"))


def test_scan_fit_is_high_at_truth_and_low_elsewhere():
    m = asymmetric_map()
    field = mcl.LikelihoodField(m)
    truth = Pose2D(1.0, 1.0, 0.3)
    bx, by = endpoints(m, truth, np.random.default_rng(0))
    assert mcl.scan_fit(field, truth, bx, by) > 0.95
    assert mcl.scan_fit(field, Pose2D(-3.0, 2.5, 2.0), bx, by) < 0.5


def numpy_scan_fit(field, pose, bx, by, tol_m, known_xy):
    """scan_fit as numpy computes it (the compiled one must give the same
    fraction): endpoints in the world, the field's float32 distance
    against the tolerance, then the known points."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    wx, wy = pose.x + c * bx - s * by, pose.y + s * bx + c * by
    o, res = field.map.origin, field.table_res_m
    col, row = np.floor((wx - o.x) / res).astype(np.int64), np.floor((wy - o.y) / res).astype(np.int64)
    rows, cols = field.dist_m.shape
    inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
    ok = np.zeros(len(bx), dtype=bool)
    ok[inside] = field.dist_m[row[inside], col[inside]] < tol_m
    if known_xy is not None and not ok.all():
        d2 = (wx[~ok, None] - known_xy[None, :, 0]) ** 2 + (wy[~ok, None] - known_xy[None, :, 1]) ** 2
        ok[~ok] = d2.min(axis=1) < tol_m**2
    return float(ok.mean())


def test_compiled_scan_fit_matches_numpy():
    m = asymmetric_map()
    field = mcl.LikelihoodField(m)
    rng = np.random.default_rng(8)
    free = mcl.free_cells_world(m, 0.3)
    fits = []
    for i in range(200):
        x, y = free[rng.integers(len(free))]
        truth = Pose2D(float(x), float(y), rng.uniform(-3.0, 3.0))
        bx, by = endpoints(m, truth, rng)
        est = Pose2D(truth.x + rng.normal(0, 0.2), truth.y + rng.normal(0, 0.2), truth.yaw + rng.normal(0, 0.2))
        known = rng.uniform(-5.0, 5.0, (20, 2)) if i % 2 else None
        tol = (0.1, 0.05, 0.3)[i % 3]
        fits.append(mcl.scan_fit(field, est, bx, by, tol, known))
        assert fits[-1] == numpy_scan_fit(field, est, bx, by, tol, known)
    assert min(fits) < 0.5 < max(fits)  # poses that fit and poses that do not
    # the tolerance is compared in the field's float32, as numpy does: a
    # distance d is not within a tolerance just above d that rounds to d
    d = np.float32(field.dist_m[field.dist_m > 0].min())
    assert field.dist_m.dtype == np.float32
    near = np.argwhere(field.dist_m == d)[0]
    x, y = m.origin.x + (near[1] + 0.5) * field.table_res_m, m.origin.y + (near[0] + 0.5) * field.table_res_m
    origin, one = Pose2D(0.0, 0.0, 0.0), (np.array([x]), np.array([y]))
    tol = float(np.nextafter(float(d), 1.0))
    assert np.float32(tol) == d and tol > float(d)
    assert mcl.scan_fit(field, origin, *one, tol_m=tol) == numpy_scan_fit(field, origin, *one, tol, None) == 0.0
    assert mcl.scan_fit(field, origin, *one, tol_m=float(d) * 1.001) == 1.0


@pytest.mark.parametrize(
    "std_xy_m,std_yaw_rad,converges",
    [
        (0.005, 3.0, False),  # tight in position, any heading: not converged
        (0.4, 0.005, False),  # one heading, spread over the room: not converged
        (0.005, 0.005, True),  # both tight: converged after conv_updates corrections
    ],
)
def test_convergence_needs_both_position_and_heading_tight(std_xy_m, std_yaw_rad, converges):
    """The rule itself: spread in position AND in yaw under the thresholds.
    One beam endpoint at the base origin weighs every heading alike, so
    the corrections leave the cloud's shape as it was drawn."""
    m = asymmetric_map()
    cfg = mcl.MCLConfig(particles=400)
    pf = mcl.ParticleFilter(m, cfg, seed=1)
    pf.init_local(Pose2D(0.0, 1.0, 0.3), std_xy_m=std_xy_m, std_yaw_rad=std_yaw_rad)
    for _ in range(cfg.conv_updates + 2):
        pf.correct(np.array([0.0]), np.array([0.0]))
    sxy, syaw = pf.spread()
    assert (sxy < cfg.conv_xy_m) == (std_xy_m < 0.05) and (syaw < cfg.conv_yaw_rad) == (std_yaw_rad < 0.05)
    assert pf.converged() is converges


def test_warm_up_leaves_a_run_no_kernel_to_load():
    from numba_warm import kernels_before_and_after

    run = """
    import numpy as np
    from reparto.framework.world import OccupancyMap, Pose2D
    occ = np.zeros((80, 100), bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    occ[30:34, 0:60] = True
    m = OccupancyMap(occ, 0.05, Pose2D(-2.0, -1.0, 0.0))
    angles = np.linspace(-2.0, 2.0, 120)
    pf = mod.ParticleFilter(m, mod.MCLConfig(particles=300, particles_spread=3000), seed=1)
    pf.init_global(3000)
    truth = Pose2D(1.0, 2.0, 0.3)
    for k in range(30):
        truth = truth.compose(Pose2D(0.02, 0.0, 0.01))
        pf.predict(np.array([0.02, 0.0, 0.01]))
        r = mod.simulate_scan(m, truth, angles, 5.0)
        sel = mod.select_beams(len(angles), 40)
        bx, by = mod.scan_endpoints_base(r[sel], angles[sel], Pose2D(0.1, 0.0, 0.0), 0.05, 5.0)
        pf.correct(bx, by, force_resample=k % 5 == 0)
        if k == 20:
            pf.w_slow, pf.w_fast = 1.0, 0.6
            pf.resample(bx, by, 0.1)
        est, cov = pf.estimate()
        pf.cluster_weight()
        pf.converged()
        mod.scan_fit(pf.field, est, bx, by)
    """
    k = kernels_before_and_after("reparto.skills.lib.mcl", run)
    used = {name for name, sigs in k["after"].items() if sigs}
    assert {"_loglik_numba", "_moved", "_gather", "_jitter", "_low_variance_indices", "_main_cluster"} <= used
    new = {name: sorted(set(k["after"][name]) - set(k["before"].get(name, []))) for name in k["after"]}
    # the scan simulation is the test's, not the filter's: warm_up leaves it alone
    assert {name: s for name, s in new.items() if s and name != "_raycast_numba"} == {}
