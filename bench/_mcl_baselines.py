"""Baselines for the MCL benchmark: the thesis' filter step (a particle
filter that ray-casts every beam of every particle on the grid), written
three ways. Benchmark code only; the skills use :mod:`reparto.skills.lib.mcl`.

Each baseline does the same work per update: move every particle by the
odometry increment plus Gaussian noise, ray-cast each beam on the
occupancy grid, weigh by the squared range differences (Gaussian,
``sigma_m``), resample by drawing with replacement.

* :func:`plain_update` -- plain Python done well: the grid as Python lists,
  exact cell-by-cell traversal (Amanatides & Woo), the noise drawn at once.
  What a careful user of the thesis' per-particle method would write.
* :func:`vectorized_update` -- the same ray casting vectorised with numpy
  over all particles and beams (ray marching at a quarter cell, each step
  over the rays still flying).
* :func:`naive_update` -- the first baseline this project used, kept only to
  explain the old figure: it marches in quarter-cell steps and indexes the
  numpy grid one cell at a time from Python (slow for numpy's per-call
  overhead, not for the method), so it overstated the speedup about sixfold.
"""

from __future__ import annotations

import math

import numpy as np
from reparto.framework.world import OccupancyMap


def _move(particles: np.ndarray, delta: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """Particles moved by the odometry increment ``delta`` (base frame) plus ``noise`` (N x 3)."""
    dx, dy, dt = delta[0] + noise[:, 0], delta[1] + noise[:, 1], delta[2] + noise[:, 2]
    th = particles[:, 2]
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([particles[:, 0] + c * dx - s * dy, particles[:, 1] + s * dx + c * dy, th + dt])


def _resample(logw: np.ndarray, particles: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    w = np.exp(logw - logw.max())
    w /= w.sum()
    return particles[rng.choice(len(particles), len(particles), p=w)]


def _measured(ranges_m: np.ndarray, max_range_m: float) -> np.ndarray:
    r = np.asarray(ranges_m, dtype=float)
    return np.where(np.isfinite(r), r, max_range_m)


# --------------------------------------------------------------------------- plain Python, done well


def _dda_axis(g: float, cell: int, direction: float, res: float) -> tuple[int, float, float]:
    """One axis of the grid traversal: the cell step (+1, -1 or 0), the ray
    length (metres) to the first cell border on this axis, and the length
    between borders. ``g`` is the ray's origin in cells, ``direction`` the
    axis component of its unit vector."""
    if direction > 0.0:
        return 1, (cell + 1 - g) * res / direction, res / direction
    if direction < 0.0:
        return -1, (cell - g) * res / direction, -res / direction
    return 0, math.inf, math.inf


def cast_dda(
    grid: list, ox: float, oy: float, res: float, x: float, y: float, c: float, s: float, max_range_m: float
) -> float:
    """Distance (m) along the ray from ``(x, y)`` in direction ``(c, s)`` to
    the first occupied or off-map cell, visiting each cell once; ``max_range_m``
    when nothing is hit. ``grid[row][col]`` truthy where occupied."""
    rows, cols = len(grid), len(grid[0])
    gx, gy = (x - ox) / res, (y - oy) / res
    col, row = math.floor(gx), math.floor(gy)
    if row < 0 or row >= rows or col < 0 or col >= cols or grid[row][col]:
        return 0.0
    step_c, t_x, dt_x = _dda_axis(gx, col, c, res)
    step_r, t_y, dt_y = _dda_axis(gy, row, s, res)
    while True:
        if t_x < t_y:
            t, col, t_x = t_x, col + step_c, t_x + dt_x
        else:
            t, row, t_y = t_y, row + step_r, t_y + dt_y
        if t > max_range_m:
            return max_range_m
        if row < 0 or row >= rows or col < 0 or col >= cols or grid[row][col]:
            return t


def plain_update(
    occ: OccupancyMap,
    particles: np.ndarray,
    ranges_m: np.ndarray,
    angles_rad: np.ndarray,
    max_range_m: float,
    sigma_m: float,
    delta: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """One filter step, per particle and per beam in plain Python (see the module docstring)."""
    grid = occ.occupied.tolist()
    ox, oy, res = occ.origin.x, occ.origin.y, occ.resolution_m
    moved = _move(particles, delta, rng.normal(0.0, 0.01, (len(particles), 3)))
    z = _measured(ranges_m, max_range_m).tolist()
    angles = [float(a) for a in angles_rad]
    inv2s2 = 0.5 / (sigma_m * sigma_m)
    cos, sin = math.cos, math.sin
    logw = np.empty(len(moved))
    for i, (x, y, th) in enumerate(moved.tolist()):
        acc = 0.0
        for a, zj in zip(angles, z):
            e = cast_dda(grid, ox, oy, res, x, y, cos(th + a), sin(th + a), max_range_m)
            acc -= (zj - e) * (zj - e) * inv2s2
        logw[i] = acc
    return _resample(logw, moved, rng)


# --------------------------------------------------------------------------- numpy, vectorised


def expected_ranges_numpy(
    occ: OccupancyMap, poses: np.ndarray, angles_rad: np.ndarray, max_range_m: float
) -> np.ndarray:
    """Ranges (N x B, metres, ``max_range_m`` for no return) from each pose
    along each beam: ray marching at a quarter cell, every ray at once, each
    step only over the rays that have not hit anything yet."""
    res, rows, cols = occ.resolution_m, occ.shape[0], occ.shape[1]
    step = 0.25 * res
    angles = np.asarray(angles_rad, dtype=float)
    th = (poses[:, 2:3] + angles[None, :]).ravel()
    x0 = np.repeat(poses[:, 0], len(angles)) - occ.origin.x
    y0 = np.repeat(poses[:, 1], len(angles)) - occ.origin.y
    c, s = np.cos(th), np.sin(th)
    out = np.full(th.shape, float(max_range_m))
    alive = np.arange(th.size)
    k = 1
    while alive.size and k * step <= max_range_m:
        r = k * step
        col = np.floor((x0[alive] + c[alive] * r) / res).astype(np.intp)
        row = np.floor((y0[alive] + s[alive] * r) / res).astype(np.intp)
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        hit = ~inside
        hit[inside] = occ.occupied[row[inside], col[inside]]
        out[alive[hit]] = r
        alive = alive[~hit]
        k += 1
    return out.reshape(len(poses), len(angles))


def vectorized_update(
    occ: OccupancyMap,
    particles: np.ndarray,
    ranges_m: np.ndarray,
    angles_rad: np.ndarray,
    max_range_m: float,
    sigma_m: float,
    delta: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """One filter step with the ray casting vectorised (see the module docstring)."""
    moved = _move(particles, delta, rng.normal(0.0, 0.01, (len(particles), 3)))
    e = expected_ranges_numpy(occ, moved, angles_rad, max_range_m)
    logw = -0.5 * (((_measured(ranges_m, max_range_m)[None, :] - e) / sigma_m) ** 2).sum(axis=1)
    return _resample(logw, moved, rng)


# --------------------------------------------------------------------------- the old one, labelled


def naive_update(
    occ: OccupancyMap,
    particles: np.ndarray,
    ranges_m: np.ndarray,
    angles_rad: np.ndarray,
    max_range_m: float,
    sigma_m: float,
    delta: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """The project's first baseline, unchanged (see the module docstring):
    a Python loop per particle, quarter-cell ray marching that reads the
    numpy grid one element at a time."""
    grid = occ.occupied
    rows, cols = grid.shape
    res = occ.resolution_m
    step = res * 0.25
    n = len(particles)
    new = np.empty_like(particles)
    logw = np.empty(n)
    for i in range(n):
        x, y, th = particles[i]
        dx = delta[0] + rng.normal(0, 0.01)
        dy = delta[1] + rng.normal(0, 0.01)
        dt = delta[2] + rng.normal(0, 0.01)
        x, y = x + math.cos(th) * dx - math.sin(th) * dy, y + math.sin(th) * dx + math.cos(th) * dy
        th = th + dt
        new[i] = (x, y, th)
        acc = 0.0
        for j in range(len(angles_rad)):
            c, s = math.cos(th + angles_rad[j]), math.sin(th + angles_rad[j])
            r = step
            expected = max_range_m
            while r <= max_range_m:
                col = int(math.floor((x + c * r - occ.origin.x) / res))
                row = int(math.floor((y + s * r - occ.origin.y) / res))
                if row < 0 or row >= rows or col < 0 or col >= cols or grid[row, col]:
                    expected = r
                    break
                r += step
            z = ranges_m[j] if math.isfinite(ranges_m[j]) else max_range_m
            acc += -0.5 * ((z - expected) / sigma_m) ** 2
        logw[i] = acc
    w = np.exp(logw - logw.max())
    w /= w.sum()
    return new[rng.choice(n, n, p=w)]


BASELINES = {"plain": plain_update, "numpy": vectorized_update, "naive_repo": naive_update}
