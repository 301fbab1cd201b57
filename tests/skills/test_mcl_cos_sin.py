"""The filter's kernels that take the particles' cosines and sines from
:func:`mcl._cos_sin` (made once per particle array) give, bit for bit, what
the kernels before gave computing them themselves (copied below as they
were, fastmath and all), on random clouds of the sizes a run uses."""

import math

import numba
import numpy as np
import pytest
from reparto.framework.world import Pose2D
from reparto.skills.lib import mcl

# --------------------------------------------------------------------------
# the kernels before (skills/lib/mcl.py at 909cf20)


@numba.njit(fastmath=True)
def _moved_before(p, ddx, ddy, ddt):
    # a new array: the particles moved by per-particle increments in their
    # own frames, yaw wrapped (readers of the old array keep theirs)
    two_pi = 2.0 * math.pi
    out = np.empty_like(p)
    for i in range(p.shape[0]):
        c = math.cos(p[i, 2])
        s = math.sin(p[i, 2])
        out[i, 0] = p[i, 0] + (c * ddx[i] - s * ddy[i])
        out[i, 1] = p[i, 1] + (s * ddx[i] + c * ddy[i])
        a = (p[i, 2] + ddt[i] + math.pi) % two_pi
        out[i, 2] = a - math.pi
    return out


@numba.njit(fastmath=True)
def _spread_before(p, w):
    # (position std in metres, circular std of yaw in radians) of a cloud
    # whose weights sum to 1; two passes, no temporaries
    mx = 0.0
    my = 0.0
    sc = 0.0
    ss = 0.0
    for i in range(p.shape[0]):
        mx += w[i] * p[i, 0]
        my += w[i] * p[i, 1]
        sc += w[i] * math.cos(p[i, 2])
        ss += w[i] * math.sin(p[i, 2])
    vx = 0.0
    vy = 0.0
    for i in range(p.shape[0]):
        vx += w[i] * (p[i, 0] - mx) ** 2
        vy += w[i] * (p[i, 1] - my) ** 2
    r = min(1.0, math.hypot(sc, ss))
    return math.sqrt(max(0.0, vx) + max(0.0, vy)), math.sqrt(-2.0 * math.log(max(r, 1e-12)))


@numba.njit(fastmath=True)
def _main_cluster_before(p, w, cx, cy, radius_m, radius_rad):
    # mask of particles within radius_m of (cx, cy) and radius_rad of the
    # circular mean yaw of those; all particles if none is near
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
            sc += w[i] * math.cos(p[i, 2])
            ss += w[i] * math.sin(p[i, 2])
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


@numba.njit(fastmath=True)
def _masked_mean_cov_before(p, w, mask):
    # weighted mean pose (circular mean yaw), 3x3 covariance and the weight
    # of the masked particles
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
            sc += w[i] * math.cos(p[i, 2])
            ss += w[i] * math.sin(p[i, 2])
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


@numba.njit(fastmath=True)
def _loglik_numba_before(particles, bx, by, table, ox, oy, inv_res, outside):
    n = particles.shape[0]
    m = bx.shape[0]
    rows, cols = table.shape
    out = np.empty(n)
    for i in range(n):
        x = particles[i, 0]
        y = particles[i, 1]
        c = math.cos(particles[i, 2])
        s = math.sin(particles[i, 2])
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


# --------------------------------------------------------------------------


def _cloud(rng, n):
    yaw = rng.uniform(-math.pi, math.pi, n) * rng.choice([1.0, 3.0])  # unwrapped yaws too
    return np.column_stack([rng.uniform(0.0, 40.0, n), rng.uniform(0.0, 30.0, n), yaw])


def _same(a, b) -> bool:
    a = a if isinstance(a, tuple) else (a,)
    b = b if isinstance(b, tuple) else (b,)
    return len(a) == len(b) and all(np.asarray(x).tobytes() == np.asarray(y).tobytes() for x, y in zip(a, b))


@pytest.mark.parametrize("n", [1, 7, 56, 2000, 2001, 20000])
def test_kernels_bit_for_bit_as_before(n):
    rng = np.random.default_rng(n)
    for _ in range(6):
        p = _cloud(rng, n)
        w = rng.random(n)
        w /= w.sum()
        cs = mcl._cos_sin(p)
        mask = rng.random(n) < 0.7
        d = [rng.normal(0.0, 0.1, n) for _ in range(3)]
        cx, cy = float(rng.uniform(10.0, 30.0)), float(rng.uniform(10.0, 20.0))
        m = int(rng.integers(1, 61))
        bx, by = rng.uniform(-5.0, 5.0, m), rng.uniform(-5.0, 5.0, m)
        table = rng.random((170, 210)).astype(np.float32)
        assert _same(_moved_before(p, *d), mcl._moved(p, cs, *d))
        assert _same(_spread_before(p, w), mcl._spread(p, cs, w))
        assert _same(_main_cluster_before(p, w, cx, cy, 10.3, 0.9), mcl._main_cluster(p, cs, w, cx, cy, 10.3, 0.9))
        assert _same(_masked_mean_cov_before(p, w, mask), mcl._masked_mean_cov(p, cs, w, mask))
        before = _loglik_numba_before(p, bx, by, table, 0.0, 0.0, 4.0, -2.3)
        assert _same(before, mcl._loglik_numba(p, cs, bx, by, table, 0.0, 0.0, 4.0, -2.3))


def test_cos_sin_made_once_per_particle_array():
    occ = np.zeros((40, 40), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    from reparto.framework.world import OccupancyMap

    pf = mcl.ParticleFilter(OccupancyMap(occ, 0.1, Pose2D(0.0, 0.0, 0.0)), mcl.MCLConfig(particles=50), seed=3)
    pf.init_local(Pose2D(2.0, 2.0, 0.4), 0.1, 0.5)
    first = pf.cos_sin()
    assert pf.cos_sin() is first
    np.testing.assert_array_equal(
        first, np.column_stack([[math.cos(v) for v in pf.particles[:, 2]], [math.sin(v) for v in pf.particles[:, 2]]])
    )
    pf.predict(np.array([0.05, 0.0, 0.1]))
    again = pf.cos_sin()
    assert again is not first
    assert again.tobytes() == mcl._cos_sin(pf.particles).tobytes()
