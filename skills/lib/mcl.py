"""Monte Carlo localization: a particle filter over planar poses.

The filter of the thesis (initialize, predict from odometry, weigh against
the laser, resample, converge by spread), done the way probabilistic
robotics does it:

* **Sensor model**: a likelihood field (Thrun et al., ch. 6.4). Each beam
  endpoint is projected from the particle into the map and scored by the
  distance to the nearest obstacle, read from one ``cv2.distanceTransform``
  of the map -- no per-particle ray casting. The per-cell log-likelihood is
  tabulated once per ``sigma`` so one beam costs one table lookup; the loop
  over particles x beams is compiled with numba (measured ~4x faster than
  the vectorized numpy version at 10000 x 60, see bench/navigation.py).
  Obstacles the map lacks that the robot recorded join the field
  (:meth:`ParticleFilter.set_known_obstacles`), and :func:`occluded_beams`
  finds the beams that end beside them on nothing the field knows, for
  the caller to leave out.
* **Motion model**: the odometry increment expressed in the previous odom
  base frame ``(dx, dy, dyaw)`` (a mecanum base moves sideways, so the
  rot-trans-rot decomposition of a differential drive does not fit), with
  Gaussian noise growing with translation and rotation.
* **Resampling**: low-variance (systematic), when the effective sample size
  falls below a fraction of the particle count.
* **Recovery**: augmented MCL (short- and long-term averages of the
  per-beam likelihood); when the short one drops below the long one the
  filter injects particles, seeded where the current scan fits best.
* **Adaptive likelihood**: ``sigma`` and the tempering of the sum over beams
  are smooth while the cloud is spread and peaked once it has converged.

Poses are world-frame ``(x_m, y_m, yaw_rad)`` rows of an ``N x 3`` array.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import cv2
import numba
import numpy as np
from reparto.framework.world import OccupancyMap, Pose2D

# --------------------------------------------------------------------------
# small pure helpers


def wrap(a: np.ndarray) -> np.ndarray:
    """Wrap angles (radians) to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def relative_motion(prev: Pose2D, cur: Pose2D) -> np.ndarray:
    """Odometry increment ``prev^-1 (+) cur`` as ``(dx_m, dy_m, dyaw_rad)``
    in the previous base frame."""
    d = prev.inverse().compose(cur)
    return np.array([d.x, d.y, d.yaw])


def circular_std(yaw: np.ndarray, w: np.ndarray) -> float:
    """Weighted circular standard deviation of angles, radians."""
    c = float(np.sum(w * np.cos(yaw)))
    s = float(np.sum(w * np.sin(yaw)))
    r = min(1.0, math.hypot(c, s))
    return math.sqrt(-2.0 * math.log(max(r, 1e-12)))


def pose_mean_cov(particles: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted mean pose (circular mean of yaw) and 3x3 covariance."""
    w = w / w.sum()
    mx = float(w @ particles[:, 0])
    my = float(w @ particles[:, 1])
    myaw = math.atan2(float(w @ np.sin(particles[:, 2])), float(w @ np.cos(particles[:, 2])))
    d = np.column_stack([particles[:, 0] - mx, particles[:, 1] - my, wrap(particles[:, 2] - myaw)])
    cov = (d * w[:, None]).T @ d
    return np.array([mx, my, myaw]), cov


def weighted_median(v: np.ndarray, w: np.ndarray) -> float:
    """Weighted median of ``v``."""
    order = np.argsort(v)
    c = np.cumsum(w[order])
    return float(v[order][min(len(v) - 1, int(np.searchsorted(c, 0.5 * c[-1])))])


def low_variance_resample(w: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n`` draws by systematic (low-variance) resampling of the
    normalized weights ``w`` (Thrun et al., Table 4.4)."""
    return _low_variance_indices(np.ascontiguousarray(w, dtype=np.float64), float(rng.random()), int(n))


def scan_endpoints_base(
    ranges_m: np.ndarray, angles_rad: np.ndarray, T_base_laser: Pose2D, range_min_m: float, range_max_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Finite beam endpoints in the base frame, metres (no-return beams dropped)."""
    ok = np.isfinite(ranges_m) & (ranges_m >= range_min_m) & (ranges_m < range_max_m)
    r = ranges_m[ok]
    a = angles_rad[ok] + T_base_laser.yaw
    return T_base_laser.x + r * np.cos(a), T_base_laser.y + r * np.sin(a)


@functools.lru_cache(maxsize=64)
def select_beams(n_total: int, n_used: int) -> np.ndarray:
    """Evenly spaced beam indices, ``n_used`` of ``n_total``; read-only and
    made once per pair (every scan asks for the same ones: a ``linspace``
    a scan cost ~30 us)."""
    idx = np.arange(n_total) if n_used >= n_total else np.linspace(0, n_total - 1, n_used).round().astype(int)
    idx.flags.writeable = False
    return idx


# --------------------------------------------------------------------------
# compiled statistics of a weighted cloud (one pass each, O(N))


@numba.njit(cache=True)
def _systematic_indices(c, u0, n):
    # c: cumulative weights ending at 1; returns searchsorted(c, (u0 + i) / n, "left")
    out = np.empty(n, dtype=np.int64)
    j = 0
    last = c.shape[0] - 1
    for i in range(n):
        u = (u0 + i) / n
        while j < last and c[j] < u:
            j += 1
        out[i] = j
    return out


@numba.njit(cache=True)
def _low_variance_indices(w, u0, n):
    # np.cumsum(w) / its last value (the same sequential sum, the same
    # divisions), then the systematic draws: one call instead of three
    c = np.empty(w.shape[0])
    acc = 0.0
    for i in range(w.shape[0]):
        acc += w[i]
        c[i] = acc
    for i in range(w.shape[0]):
        c[i] /= acc
    return _systematic_indices(c, u0, n)


@numba.njit(cache=True)
def _cos_sin(p):
    # cos and sin of every particle's yaw (N x 2), for the kernels below:
    # each computed them itself (libm's, the same values: no fastmath here,
    # and a call is not vectorised), up to five times per particle and scan
    n = p.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        out[i, 0] = math.cos(p[i, 2])
        out[i, 1] = math.sin(p[i, 2])
    return out


@numba.njit(cache=True, fastmath=True)
def _moved(p, cs, ddx, ddy, ddt):
    # a new array: the particles moved by per-particle increments in their
    # own frames, yaw wrapped (readers of the old array keep theirs); cs:
    # _cos_sin(p), made once per particle array
    two_pi = 2.0 * math.pi
    out = np.empty_like(p)
    for i in range(p.shape[0]):
        c = cs[i, 0]
        s = cs[i, 1]
        out[i, 0] = p[i, 0] + (c * ddx[i] - s * ddy[i])
        out[i, 1] = p[i, 1] + (s * ddx[i] + c * ddy[i])
        a = (p[i, 2] + ddt[i] + math.pi) % two_pi
        out[i, 2] = a - math.pi
    return out


@numba.njit(cache=True, fastmath=True)
def _jitter(p, jx, jy, jt):
    # add world-frame noise to every particle, yaw wrapped
    two_pi = 2.0 * math.pi
    for i in range(p.shape[0]):
        p[i, 0] += jx[i]
        p[i, 1] += jy[i]
        p[i, 2] = (p[i, 2] + jt[i] + math.pi) % two_pi - math.pi


@numba.njit(cache=True)
def _gather(p, idx, extra):
    # rows idx of p, then the rows of extra, as one new C array
    # (numpy's fancy indexing and vstack cost more than the copy itself)
    m = idx.shape[0]
    out = np.empty((m + extra.shape[0], 3))
    for i in range(m):
        k = idx[i]
        out[i, 0] = p[k, 0]
        out[i, 1] = p[k, 1]
        out[i, 2] = p[k, 2]
    for i in range(extra.shape[0]):
        out[m + i, 0] = extra[i, 0]
        out[m + i, 1] = extra[i, 1]
        out[m + i, 2] = extra[i, 2]
    return out


@numba.njit(cache=True, fastmath=True)
def _spread(p, cs, w):
    # (position std in metres, circular std of yaw in radians) of a cloud
    # whose weights sum to 1; two passes, no temporaries; cs: _cos_sin(p)
    mx = 0.0
    my = 0.0
    sc = 0.0
    ss = 0.0
    for i in range(p.shape[0]):
        mx += w[i] * p[i, 0]
        my += w[i] * p[i, 1]
        sc += w[i] * cs[i, 0]
        ss += w[i] * cs[i, 1]
    vx = 0.0
    vy = 0.0
    for i in range(p.shape[0]):
        vx += w[i] * (p[i, 0] - mx) ** 2
        vy += w[i] * (p[i, 1] - my) ** 2
    r = min(1.0, math.hypot(sc, ss))
    return math.sqrt(max(0.0, vx) + max(0.0, vy)), math.sqrt(-2.0 * math.log(max(r, 1e-12)))


@numba.njit(cache=True)
def _hist_median(v, w, lo, bin_m, nbins):
    # weighted median of v to within one bin (values outside [lo, lo + nbins
    # bin_m) fall into the end bins): the cluster centre needs no more
    h = np.zeros(nbins)
    total = 0.0
    for i in range(v.shape[0]):
        k = int(math.floor((v[i] - lo) / bin_m))
        k = min(max(k, 0), nbins - 1)
        h[k] += w[i]
        total += w[i]
    acc = 0.0
    for k in range(nbins):
        acc += h[k]
        if acc >= 0.5 * total:
            return lo + (k + 0.5) * bin_m
    return lo + (nbins - 0.5) * bin_m


@numba.njit(cache=True, fastmath=True)
def _main_cluster(p, cs, w, cx, cy, radius_m, radius_rad):
    # mask of particles within radius_m of (cx, cy) and radius_rad of the
    # circular mean yaw of those; all particles if none is near; cs: _cos_sin(p)
    n = p.shape[0]
    near = np.empty(n, dtype=np.bool_)
    sc = 0.0
    ss = 0.0
    any_near = False
    r2 = radius_m * radius_m
    for i in range(n):
        d2 = (p[i, 0] - cx) ** 2 + (p[i, 1] - cy) ** 2
        near[i] = d2 < r2
        if near[i]:
            any_near = True
            sc += w[i] * cs[i, 0]
            ss += w[i] * cs[i, 1]
    if not any_near:
        near[:] = True
        return near
    yaw = math.atan2(ss, sc)
    two_pi = 2.0 * math.pi
    for i in range(n):
        if near[i]:
            d = (p[i, 2] - yaw + math.pi) % two_pi - math.pi
            near[i] = abs(d) < radius_rad
    return near


@numba.njit(cache=True, fastmath=True)
def _masked_mean_cov(p, cs, w, mask):
    # weighted mean pose (circular mean yaw), 3x3 covariance and the weight
    # of the masked particles; cs: _cos_sin(p)
    tw = 0.0
    mx = 0.0
    my = 0.0
    sc = 0.0
    ss = 0.0
    for i in range(p.shape[0]):
        if mask[i]:
            tw += w[i]
            mx += w[i] * p[i, 0]
            my += w[i] * p[i, 1]
            sc += w[i] * cs[i, 0]
            ss += w[i] * cs[i, 1]
    mean = np.zeros(3)
    cov = np.zeros((3, 3))
    if tw <= 0.0:
        return mean, cov, 0.0
    mx /= tw
    my /= tw
    yaw = math.atan2(ss, sc)
    two_pi = 2.0 * math.pi
    d = np.empty(3)
    for i in range(p.shape[0]):
        if mask[i]:
            d[0] = p[i, 0] - mx
            d[1] = p[i, 1] - my
            d[2] = (p[i, 2] - yaw + math.pi) % two_pi - math.pi
            wi = w[i] / tw
            for a in range(3):
                for b in range(3):
                    cov[a, b] += wi * d[a] * d[b]
    mean[0] = mx
    mean[1] = my
    mean[2] = yaw
    return mean, cov, tw


# --------------------------------------------------------------------------
# the likelihood field


@numba.njit(cache=True, fastmath=True)
def _loglik_numba(particles, cs, bx, by, table, ox, oy, inv_res, outside):
    # cs: _cos_sin(particles)
    n = particles.shape[0]
    m = bx.shape[0]
    rows, cols = table.shape
    out = np.empty(n)
    for i in range(n):
        x = particles[i, 0]
        y = particles[i, 1]
        c = cs[i, 0]
        s = cs[i, 1]
        acc = 0.0
        for j in range(m):
            col = int(math.floor((x + c * bx[j] - s * by[j] - ox) * inv_res))
            row = int(math.floor((y + s * bx[j] + c * by[j] - oy) * inv_res))
            if 0 <= row < rows and 0 <= col < cols:
                acc += table[row, col]
            else:
                acc += outside
        out[i] = acc
    return out


@dataclass
class LikelihoodField:
    """Distance to the nearest obstacle for every cell, and the per-beam
    log-likelihood table derived from it for a given ``sigma_m``.

    ``p(z) = z_hit * N(d; 0, sigma) + z_rand`` (unnormalized Gaussian, so a
    perfect hit scores ``z_hit + z_rand``); endpoints outside the map score
    ``z_rand``. The field is tabulated ``oversample`` times finer than the
    map so the likelihood is not flat over a whole map cell (a 5 cm map
    otherwise limits tracking to about a cell).
    """

    map: OccupancyMap
    z_hit: float = 0.9
    z_rand: float = 0.1
    oversample: int = 4
    impl: str = "numba"
    """``numba`` (default, measured faster) or ``numpy`` (reference)."""
    dist_m: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        k = max(1, int(self.oversample))
        occ = self.map.occupied
        if k > 1:
            occ = np.kron(occ, np.ones((k, k), dtype=bool))
        free = (~occ).astype(np.uint8)
        outside = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float32)
        inside = cv2.distanceTransform(occ.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float32)
        # unsigned distance to the obstacle *boundary* (where a real beam
        # ends): from a free cell to the nearest obstacle cell's edge, and
        # from inside an obstacle to the nearest free cell's edge, so an
        # endpoint pushed deep into a thick obstacle scores badly too
        self.table_res_m = self.map.resolution_m / k
        self.dist_m = (np.maximum(outside - 0.5, 0.0) + np.maximum(inside - 0.5, 0.0)) * self.table_res_m
        self._tables: dict[float, tuple[np.ndarray, float]] = {}

    def table(self, sigma_m: float) -> tuple[np.ndarray, float]:
        """``(log p per cell, log p outside the map)`` for ``sigma_m``."""
        key = round(float(sigma_m), 4)
        if key not in self._tables:
            d = self.dist_m
            t = np.log(self.z_hit * np.exp(-0.5 * (d / key) ** 2) + self.z_rand).astype(np.float32)
            self._tables[key] = (t, float(math.log(self.z_rand)))
            if len(self._tables) > 32:
                self._tables.pop(next(iter(self._tables)))
        return self._tables[key]

    def loglik(
        self,
        particles: np.ndarray,
        bx: np.ndarray,
        by: np.ndarray,
        sigma_m: float,
        cos_sin: np.ndarray | None = None,
    ) -> np.ndarray:
        """Sum over beams of log p(endpoint) for each particle (numba);
        ``cos_sin``: the cosines and sines of the particles' yaws if known
        (``N x 2``, as :meth:`ParticleFilter.cos_sin`)."""
        if self.impl == "numpy":
            return self.loglik_numpy(particles, bx, by, sigma_m)
        t, outside = self.table(sigma_m)
        o = self.map.origin
        p = np.ascontiguousarray(particles, dtype=np.float64)
        return _loglik_numba(
            p,
            _cos_sin(p) if cos_sin is None else cos_sin,
            np.ascontiguousarray(bx, dtype=np.float64),
            np.ascontiguousarray(by, dtype=np.float64),
            t,
            o.x,
            o.y,
            1.0 / self.table_res_m,
            outside,
        )

    def loglik_numpy(self, particles: np.ndarray, bx: np.ndarray, by: np.ndarray, sigma_m: float) -> np.ndarray:
        """The same sum, vectorized with numpy (the benchmark's reference)."""
        t, outside = self.table(sigma_m)
        o = self.map.origin
        c = np.cos(particles[:, 2])[:, None]
        s = np.sin(particles[:, 2])[:, None]
        wx = particles[:, 0:1] + c * bx[None, :] - s * by[None, :]
        wy = particles[:, 1:2] + s * bx[None, :] + c * by[None, :]
        col = np.floor((wx - o.x) / self.table_res_m).astype(np.int64)
        row = np.floor((wy - o.y) / self.table_res_m).astype(np.int64)
        rows, cols = t.shape
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        vals = np.full(wx.shape, outside)
        vals[inside] = t[row[inside], col[inside]]
        return vals.sum(axis=1)


def free_cells_world(m: OccupancyMap, clearance_m: float = 0.0) -> np.ndarray:
    """World (x, y) centres of cells farther than ``clearance_m`` from any
    obstacle (and known), as an ``K x 2`` array."""
    free = (~m.occupied).astype(np.uint8)
    dist = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * m.resolution_m
    ok = dist > clearance_m
    if m.unknown is not None:
        ok &= ~m.unknown
    rows, cols = np.nonzero(ok)
    x, y = m.cell_to_world(rows, cols)
    return np.column_stack([x, y])


# --------------------------------------------------------------------------
# unmapped obstacles the robot recorded


def occupancy_with_points(m: OccupancyMap, points_xy: np.ndarray) -> OccupancyMap:
    """The map with every cell that holds one of ``points_xy`` (world
    ``K x 2`` metres; points off the map are dropped) marked occupied: the
    map plus the obstacles the robot recorded, for a likelihood field that
    explains beams ending on them."""
    occ = m.occupied.copy()
    rows, cols = _point_cells(m, points_xy)
    occ[rows, cols] = True
    return OccupancyMap(occ, m.resolution_m, m.origin, m.unknown)


def _point_cells(m: OccupancyMap, points_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    rows, cols = m.world_to_cell(p[:, 0], p[:, 1])
    ok = (rows >= 0) & (rows < m.shape[0]) & (cols >= 0) & (cols < m.shape[1])
    return rows[ok], cols[ok]


def distance_to_points_m(m: OccupancyMap, points_xy: np.ndarray) -> np.ndarray:
    """For every map cell, the distance (metres, cell centre to cell
    centre) to the nearest cell holding one of ``points_xy``; ``inf``
    everywhere when there is none."""
    rows, cols = _point_cells(m, points_xy)
    if len(rows) == 0:
        return np.full(m.shape, np.inf, dtype=np.float32)
    free = np.ones(m.shape, dtype=np.uint8)
    free[rows, cols] = 0
    return cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * np.float32(m.resolution_m)


def occluded_beams(
    near_dist_m: np.ndarray,
    field: LikelihoodField,
    pose: Pose2D,
    bx: np.ndarray,
    by: np.ndarray,
    near_m: float,
    fit_m: float,
) -> np.ndarray:
    """Mask of the beams (endpoints in the base frame, metres) that, with
    the base at ``pose``, end within ``near_m`` of a recorded obstacle
    (``near_dist_m``: :func:`distance_to_points_m` on ``field``'s map) but
    farther than ``fit_m`` from any obstacle of ``field`` (the map plus the
    recorded points): the faces of an unmapped object the robot did not
    record. Such a beam says nothing about the pose -- it ends where the map
    cannot explain it whatever the pose -- yet a likelihood field would let
    it pull the estimate toward wherever it happens to land on a wall; the
    filter leaves it out (as AMCL's beam skipping does)."""
    m = field.map
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    wx = pose.x + c * bx - s * by
    wy = pose.y + s * bx + c * by
    rows, cols = m.world_to_cell(wx, wy)
    inside = (rows >= 0) & (rows < m.shape[0]) & (cols >= 0) & (cols < m.shape[1])
    out = np.zeros(len(bx), dtype=bool)
    r, cc = rows[inside], cols[inside]
    near = near_dist_m[r, cc] < near_m
    k = max(1, int(field.oversample))
    fr = np.floor((wy[inside] - m.origin.y) / field.table_res_m).astype(int)
    fc = np.floor((wx[inside] - m.origin.x) / field.table_res_m).astype(int)
    fr = np.clip(fr, 0, m.shape[0] * k - 1)
    fc = np.clip(fc, 0, m.shape[1] * k - 1)
    out[inside] = near & (field.dist_m[fr, fc] >= fit_m)
    return out


# --------------------------------------------------------------------------
# the filter


@dataclass
class MCLConfig:
    """Filter parameters (SI units)."""

    particles: int = 2000
    """Particle count while tracking (global initialization may use more)."""
    alpha_trans: float = 0.05
    """Translation noise std per metre travelled."""
    alpha_rot: float = 0.05
    """Rotation noise std per radian turned."""
    alpha_trans_rot: float = 0.01
    """Translation noise std (m) per radian turned."""
    alpha_rot_trans: float = 0.02
    """Rotation noise std (rad) per metre travelled."""
    min_trans_std_m: float = 0.003
    min_rot_std_rad: float = 0.003
    sigma_track_m: float = 0.05
    """Likelihood-field std once converged (peaked)."""
    sigma_spread_m: float = 0.25
    """Likelihood-field std while the cloud is spread (smooth)."""
    temper_track: float = 4.0
    """Divide the sum of per-beam log-likelihoods by this once converged
    (beams are not independent)."""
    temper_spread: float = 30.0
    """... and by this while the cloud is spread (smooth weights, so one
    scan does not collapse the cloud onto a wrong mode)."""
    roughen: float = 0.2
    """After resampling, jitter particles by this fraction of the current
    likelihood sigma (metres; the same number in radians for yaw), so
    duplicates spread out and the cloud can climb to the true peak."""
    particles_spread: int = 0
    """Particle count kept while the cloud is wider than ``spread_m``
    (0: the same as ``particles``)."""
    spread_m: float = 0.5
    resample_neff: float = 0.5
    """Resample when N_eff < this fraction of N."""
    alpha_slow: float = 0.01
    alpha_fast: float = 0.2
    max_inject: float = 0.2
    """At most this fraction of particles injected per update."""
    seed_oversample: int = 8
    """Injected particles: best of this many uniform candidates each."""
    conv_xy_m: float = 0.05
    conv_yaw_rad: float = 0.05
    conv_updates: int = 6
    """Converged: spread under the thresholds for this many corrections."""
    clearance_m: float = 0.15
    """Uniform samples keep this far from obstacles (the robot's body)."""


_NO_POSES = np.zeros((0, 3))


class ParticleFilter:
    """MCL over an :class:`OccupancyMap` with a likelihood-field sensor model.

    ``predict(delta)`` applies an odometry increment, ``correct(bx, by)``
    weighs the particles by beam endpoints given in the base frame and
    resamples, ``estimate()`` returns the weighted mean and covariance.

    The statistics of the cloud (spread, main cluster, estimate) are
    computed by compiled single passes and cached until the particles or the
    weights change, so asking for them again between updates is free.
    """

    def __init__(
        self, occ: OccupancyMap, config: MCLConfig | None = None, seed: int = 0, field: LikelihoodField | None = None
    ):
        self.map = occ
        self.cfg = config or MCLConfig()
        self.rng = np.random.default_rng(seed)
        self.field = field or LikelihoodField(occ)
        self.map_field = self.field
        """The field of the map alone; ``field`` adds the recorded obstacles."""
        self.near_known_m: np.ndarray | None = None
        """Per map cell, metres to the nearest recorded obstacle point (None: none)."""
        self._known_key: bytes = b""
        self.free_xy = free_cells_world(occ, self.cfg.clearance_m)
        if len(self.free_xy) == 0:
            self.free_xy = free_cells_world(occ, 0.0)
        self.particles = np.zeros((0, 3))
        self.weights = np.zeros(0)
        self.w_slow = 0.0
        self.w_fast = 0.0
        self.updates = 0
        self.tight_updates = 0
        self._cache: dict = {}
        self._spread_after_correct: tuple[float, float] | None = None
        self._cos_sin_of: np.ndarray | None = None
        self._cos_sin = np.zeros((0, 2))

    def _changed(self) -> None:
        """The particles or weights changed: drop the cached statistics."""
        self._cache.clear()

    def cos_sin(self) -> np.ndarray:
        """Cosine and sine of every particle's yaw (``N x 2``), computed once
        per particle array (the filter replaces the array whenever particles
        move, never writes into it): the prediction, the likelihood and the
        cloud's statistics all need them, and each computing its own cost
        up to five libm calls per particle and scan."""
        if self._cos_sin_of is not self.particles:
            self._cos_sin = _cos_sin(np.ascontiguousarray(self.particles, dtype=np.float64))
            self._cos_sin_of = self.particles
        return self._cos_sin

    def set_known_obstacles(self, points_xy: np.ndarray | None) -> bool:
        """Obstacles the map lacks that the robot recorded (world ``K x 2``
        metres, None or empty: none): the likelihood field becomes that of
        the map plus their cells, so beams ending on them fit. Rebuilt only
        when the points change (a few ms); returns whether they did."""
        pts = np.zeros((0, 2)) if points_xy is None else np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        key = pts.tobytes()
        if key == self._known_key:
            return False
        self._known_key = key
        base = self.map_field
        if len(pts) == 0:
            self.field, self.near_known_m = base, None
        else:
            self.field = LikelihoodField(
                occupancy_with_points(base.map, pts),
                z_hit=base.z_hit,
                z_rand=base.z_rand,
                oversample=base.oversample,
                impl=base.impl,
            )
            self.near_known_m = distance_to_points_m(base.map, pts)
        return True

    # --- initialization
    def uniform_poses(self, n: int) -> np.ndarray:
        """``n`` poses uniform over free space, yaw uniform."""
        idx = self.rng.integers(0, len(self.free_xy), n)
        jitter = (self.rng.random((n, 2)) - 0.5) * self.map.resolution_m
        yaw = self.rng.uniform(-np.pi, np.pi, n)
        return np.column_stack([self.free_xy[idx] + jitter, yaw])

    def init_global(self, n: int | None = None) -> None:
        """Particles uniform over the free map."""
        n = n or self.cfg.particles
        self.particles = self.uniform_poses(n)
        self.weights = np.full(n, 1.0 / n)
        self.w_slow = self.w_fast = 0.0
        self.tight_updates = 0
        self._spread_after_correct = None
        self._changed()

    def init_local(self, pose: Pose2D, std_xy_m: float = 0.3, std_yaw_rad: float = 0.3, n: int | None = None) -> None:
        """Particles Gaussian around ``pose``."""
        n = n or self.cfg.particles
        p = np.empty((n, 3))
        p[:, 0] = pose.x + self.rng.normal(0, std_xy_m, n)
        p[:, 1] = pose.y + self.rng.normal(0, std_xy_m, n)
        p[:, 2] = wrap(pose.yaw + self.rng.normal(0, std_yaw_rad, n))
        self.particles = p
        self.weights = np.full(n, 1.0 / n)
        self.w_slow = self.w_fast = 0.0
        self.tight_updates = 0
        self._spread_after_correct = None
        self._changed()

    # --- prediction
    def predict(self, delta: np.ndarray) -> None:
        """Apply the odometry increment ``(dx, dy, dyaw)`` (previous base
        frame) to every particle, with noise."""
        dx, dy, dth = (float(v) for v in delta)
        n = len(self.particles)
        trans = math.hypot(dx, dy)
        cfg = self.cfg
        st = cfg.alpha_trans * trans + cfg.alpha_trans_rot * abs(dth) + cfg.min_trans_std_m
        sr = cfg.alpha_rot * abs(dth) + cfg.alpha_rot_trans * trans + cfg.min_rot_std_rad
        if trans < 1e-6 and abs(dth) < 1e-6:
            st, sr = cfg.min_trans_std_m * 0.2, cfg.min_rot_std_rad * 0.2
        noise = self.rng.standard_normal((3, n))
        p = np.ascontiguousarray(self.particles, dtype=np.float64)
        self.particles = _moved(p, self.cos_sin(), dx + st * noise[0], dy + st * noise[1], dth + sr * noise[2])
        self._changed()

    # --- correction
    def spread(self) -> tuple[float, float]:
        """(std of position in metres, circular std of yaw in radians)."""
        if "spread" not in self._cache:
            self._cache["spread"] = _spread(np.ascontiguousarray(self.particles), self.cos_sin(), self.weights)
        return self._cache["spread"]

    def sigma_now(self) -> tuple[float, float]:
        """Adaptive likelihood: ``(sigma_m, temper)``, smooth while the cloud
        is spread, peaked once it has converged (interpolated by spread)."""
        cfg = self.cfg
        # the spread left by the last correction: prediction between two
        # scans widens the cloud by millimetres, not worth another pass
        sxy, _ = self._cache.get("spread") or self._spread_after_correct or self.spread()
        sigma = float(min(max(0.5 * sxy, cfg.sigma_track_m), cfg.sigma_spread_m))  # np.clip: a few us more
        # quantize to 10 % steps so the per-sigma tables are cached
        sigma = min(cfg.sigma_spread_m, cfg.sigma_track_m * 1.1 ** round(math.log(sigma / cfg.sigma_track_m, 1.1)))
        f = (sigma - cfg.sigma_track_m) / max(1e-9, cfg.sigma_spread_m - cfg.sigma_track_m)
        return sigma, cfg.temper_track + f * (cfg.temper_spread - cfg.temper_track)

    def correct(self, bx: np.ndarray, by: np.ndarray, force_resample: bool = False) -> None:
        """Weigh by the scan endpoints (base frame, metres), update the
        recovery averages, resample when degenerate, inject when lost."""
        if len(bx) == 0:
            return
        cfg = self.cfg
        sigma, temper = self.sigma_now()
        ll = self.field.loglik(self.particles, bx, by, sigma, self.cos_sin())
        # per-beam mean likelihood of each particle: the scale-free quantity
        # augmented MCL compares over time
        per_beam = np.exp(ll / len(bx))
        w_avg = float(self.weights @ per_beam)
        if self.updates == 0 or self.w_slow == 0.0:
            self.w_slow = self.w_fast = w_avg
        else:
            self.w_slow += cfg.alpha_slow * (w_avg - self.w_slow)
            self.w_fast += cfg.alpha_fast * (w_avg - self.w_fast)
        self.updates += 1
        logw = np.log(self.weights + 1e-300) + ll / temper
        logw -= logw.max()
        w = np.exp(logw)
        self.weights = w / w.sum()
        self._changed()
        neff = 1.0 / float(self.weights @ self.weights)
        if force_resample or neff < cfg.resample_neff * len(self.weights):
            n = cfg.particles
            if cfg.particles_spread and self.spread()[0] > cfg.spread_m:
                n = max(n, cfg.particles_spread)
            self.resample(bx, by, sigma, n)
        sxy, syaw = self._spread_after_correct = self.spread()
        tight = sxy < cfg.conv_xy_m and syaw < cfg.conv_yaw_rad
        self.tight_updates = self.tight_updates + 1 if tight else 0

    def inject_fraction(self) -> float:
        """Fraction of particles to replace (augmented MCL)."""
        if self.w_slow <= 0.0:
            return 0.0
        return float(min(max(1.0 - self.w_fast / self.w_slow, 0.0), self.cfg.max_inject))

    def resample(
        self,
        bx: np.ndarray | None = None,
        by: np.ndarray | None = None,
        sigma: float | None = None,
        n: int | None = None,
    ) -> None:
        """Low-variance resampling to ``n`` particles (default: the config's
        count), replacing a fraction with scan-seeded random poses."""
        n = n or self.cfg.particles
        n_inj = int(round(self.inject_fraction() * n)) if bx is not None else 0
        idx = low_variance_resample(self.weights, n - n_inj, self.rng)
        extra = self.seeded_poses(n_inj, bx, by, sigma or self.cfg.sigma_spread_m) if n_inj > 0 else _NO_POSES
        kept = _gather(np.ascontiguousarray(self.particles, dtype=np.float64), idx, extra)
        if self.cfg.roughen > 0.0:
            r = self.cfg.roughen * (sigma or self.cfg.sigma_track_m)
            jitter = r * self.rng.standard_normal((3, n))
            _jitter(kept, jitter[0], jitter[1], jitter[2])
        self.particles = kept
        self.weights = np.full(n, 1.0 / n)
        self._changed()

    def seeded_poses(self, n: int, bx: np.ndarray, by: np.ndarray, sigma: float) -> np.ndarray:
        """``n`` uniform poses, each the best-fitting of ``seed_oversample``
        candidates against the current scan."""
        k = max(1, self.cfg.seed_oversample)
        cand = self.uniform_poses(n * k)
        ll = self.field.loglik(cand, bx, by, sigma).reshape(n, k)
        best = np.argmax(ll, axis=1)
        return cand.reshape(n, k, 3)[np.arange(n), best]

    # --- output
    MEDIAN_BIN_M = 0.02
    """Resolution of the weighted median that centres the main cluster."""

    def main_cluster(self, radius_m: float = 0.3, radius_rad: float = 0.3) -> np.ndarray:
        """Mask of the particles near the weighted median position (to
        ``MEDIAN_BIN_M``) and the mean heading there: the mode the estimate
        reports, robust to injected or stray particles."""
        key = ("cluster", radius_m, radius_rad)
        if key not in self._cache:
            p, w = np.ascontiguousarray(self.particles), self.weights
            o, b = self.map.origin, self.MEDIAN_BIN_M
            rows, cols = self.map.shape
            cx = _hist_median(p[:, 0], w, o.x, b, int(math.ceil(cols * self.map.resolution_m / b)) + 1)
            cy = _hist_median(p[:, 1], w, o.y, b, int(math.ceil(rows * self.map.resolution_m / b)) + 1)
            self._cache[key] = _main_cluster(p, self.cos_sin(), w, cx, cy, radius_m, radius_rad)
        return self._cache[key]

    def _cluster_summary(self) -> tuple[Pose2D, np.ndarray, float]:
        if "summary" not in self._cache:
            sel = self.main_cluster()
            p, cs = np.ascontiguousarray(self.particles), self.cos_sin()
            mean, cov, weight = _masked_mean_cov(p, cs, self.weights, sel)
            if weight <= 0.0:
                mean, cov, _ = _masked_mean_cov(p, cs, self.weights, np.ones(len(p), dtype=np.bool_))
            self._cache["summary"] = (Pose2D(float(mean[0]), float(mean[1]), float(mean[2])), cov, float(weight))
        return self._cache["summary"]

    def estimate(self) -> tuple[Pose2D, np.ndarray]:
        """Weighted mean and covariance of the main cluster."""
        pose, cov, _ = self._cluster_summary()
        return pose, cov

    def cluster_weight(self) -> float:
        """Share of the weight in the main cluster (near 1 when tracking)."""
        return self._cluster_summary()[2]

    def converged(self) -> bool:
        """The spread stayed under the thresholds for ``conv_updates``
        corrections in a row."""
        return self.tight_updates >= self.cfg.conv_updates


@numba.njit(cache=True)
def _near_boundary(dist, ox, oy, res, x, y, c, s, bx, by, tol):
    # per endpoint: inside the table and within tol of a boundary; world
    # endpoints out as well. No fastmath: the same IEEE steps as the numpy
    # expressions this replaced, and tol in the table's float32, as numpy
    # compared it (one call instead of ~15 small numpy ones per scan)
    rows, cols = dist.shape
    n = bx.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    wx = np.empty(n)
    wy = np.empty(n)
    for j in range(n):
        wx[j] = x + c * bx[j] - s * by[j]
        wy[j] = y + s * bx[j] + c * by[j]
        col = int(math.floor((wx[j] - ox) / res))
        row = int(math.floor((wy[j] - oy) / res))
        if 0 <= row < rows and 0 <= col < cols:
            ok[j] = dist[row, col] < tol
    return ok, wx, wy


def scan_fit(
    field: LikelihoodField,
    pose: Pose2D,
    bx: np.ndarray,
    by: np.ndarray,
    tol_m: float = 0.1,
    known_xy: np.ndarray | None = None,
) -> float:
    """Fraction of scan endpoints (base frame, metres) that land within
    ``tol_m`` of a mapped obstacle boundary, or of a ``known_xy`` point
    (world ``K x 2``: obstacles seen earlier that the map lacks), when the
    base is at ``pose``: near 1 when the pose explains the scan, low after a
    kidnapping (the cue that the estimate is wrong however tight the cloud
    is)."""
    if len(bx) == 0:
        return 1.0
    o = field.map.origin
    ok, wx, wy = _near_boundary(
        field.dist_m,
        o.x,
        o.y,
        field.table_res_m,
        float(pose.x),
        float(pose.y),
        math.cos(pose.yaw),
        math.sin(pose.yaw),
        np.ascontiguousarray(bx, dtype=np.float64),
        np.ascontiguousarray(by, dtype=np.float64),
        field.dist_m.dtype.type(tol_m),
    )
    if known_xy is not None and len(known_xy) and not ok.all():
        k = np.asarray(known_xy, dtype=float).reshape(-1, 2)
        miss = ~ok
        d2 = (wx[miss, None] - k[None, :, 0]) ** 2 + (wy[miss, None] - k[None, :, 1]) ** 2
        ok[miss] = d2.min(axis=1) < tol_m**2
    return float(ok.mean())


# --------------------------------------------------------------------------
# warm-up


def warm_up() -> float:
    """Dispatch every kernel a filter's run uses once, on a tiny map with
    the dtypes and layouts of a real run, and return the wall seconds it
    took.

    numba resolves a kernel's type signature and loads its machine code
    from the cache (or compiles it) on the first call in a process: ~0.4 s
    over these kernels, which would otherwise fall on the first tick of
    the skill that localizes. Set-up calls this (``localize_global``'s
    preload), so the run's ticks find them loaded. Each path is taken:
    prediction, correction, resampling with injection, the statistics."""
    import time

    t0 = time.perf_counter()
    occ = np.zeros((16, 16), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    pf = ParticleFilter(OccupancyMap(occ, 0.1, Pose2D(0.0, 0.0, 0.0)), MCLConfig(particles=8), seed=0)
    pf.init_local(Pose2D(0.8, 0.8, 0.0), 0.05, 0.05)
    bx, by = np.array([0.6, 0.0, -0.6]), np.array([0.0, 0.6, 0.0])
    pf.predict(np.array([0.01, 0.0, 0.01]))
    pf.correct(bx, by, force_resample=True)
    pf.w_slow, pf.w_fast = 1.0, 0.5  # lost: the resampling injects scan-seeded poses
    pf.resample(bx, by, 0.1)
    est, _ = pf.estimate()
    scan_fit(pf.field, est, bx, by)
    return time.perf_counter() - t0


# --------------------------------------------------------------------------
# ray casting (simulated scans for tests and benchmarks; the baselines are in bench/_mcl_baselines.py)


@numba.njit(cache=True, fastmath=True)
def _raycast_numba(occ, ox, oy, res, x, y, yaw, angles, max_range):
    rows, cols = occ.shape
    out = np.empty(angles.shape[0])
    step = res * 0.25
    n_steps = int(max_range / step) + 1
    for j in range(angles.shape[0]):
        c = math.cos(yaw + angles[j])
        s = math.sin(yaw + angles[j])
        r_hit = np.inf
        for k in range(1, n_steps + 1):
            r = k * step
            col = int(math.floor((x + c * r - ox) / res))
            row = int(math.floor((y + s * r - oy) / res))
            if row < 0 or row >= rows or col < 0 or col >= cols or occ[row, col]:
                r_hit = r
                break
        out[j] = r_hit if r_hit <= max_range else np.inf
    return out


def simulate_scan(m: OccupancyMap, pose: Pose2D, angles_rad: np.ndarray, max_range_m: float) -> np.ndarray:
    """Ranges (metres, ``inf`` for no return) a perfect laser at ``pose``
    would measure on the occupancy grid: ray marching at a quarter cell."""
    return _raycast_numba(
        m.occupied,
        m.origin.x,
        m.origin.y,
        m.resolution_m,
        pose.x,
        pose.y,
        pose.yaw,
        np.asarray(angles_rad, dtype=np.float64),
        max_range_m,
    )
