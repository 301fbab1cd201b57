"""The 2D laser: PhysX raycasts against the physical scene.

Because it casts against what is physically there (not the map), obstacles
the map does not know show up in the scans. Defaults follow a Hokuyo
URG-04LX: 240 deg field of view, 0.02..5.6 m. A beam with no return within
range reads ``inf`` (REP 117); returns get Gaussian noise of
``noise_std_m`` and are clipped to ``[range_min, range_max]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..world import LaserScan, Pose2D


@dataclass(frozen=True)
class LaserConfig:
    beams: int = 240
    fov_rad: float = math.radians(240.0)
    range_min_m: float = 0.02
    range_max_m: float = 5.6
    rate_hz: float = 10.0
    noise_std_m: float = 0.01


def beam_angles(cfg: LaserConfig) -> tuple[float, float]:
    """(angle_min, increment) in the laser frame, radians, beams spanning the FOV inclusive."""
    inc = cfg.fov_rad / (cfg.beams - 1) if cfg.beams > 1 else 0.0
    return -cfg.fov_rad / 2, inc


class Laser:
    """Casts ``cfg.beams`` rays in the horizontal plane of the laser frame."""

    def __init__(self, physx_system, cfg: LaserConfig, T_base_laser: Pose2D, height_m: float, rng: np.random.Generator):
        self.system = physx_system
        self.cfg = cfg
        self.T_base_laser = T_base_laser
        self.height_m = height_m
        self.rng = rng
        self.angle_min, self.increment = beam_angles(cfg)
        self.angles = self.angle_min + self.increment * np.arange(cfg.beams)
        # the raycasts' arguments, filled in place every scan: PhysX takes
        # float32 3-vectors, and the row views of one buffer cost nothing to
        # reuse where a fresh stack, cast and list of rows cost ~40 us a scan
        self._origin = np.zeros(3, dtype=np.float32)
        self._dirs = np.zeros((cfg.beams, 3), dtype=np.float32)
        self._dir_rows = list(self._dirs)

    def true_ranges(self, T_world_laser: Pose2D) -> np.ndarray:
        """Noise-free ranges (inf: no return) from the laser pose in the world."""
        origin = self._origin
        origin[0], origin[1], origin[2] = T_world_laser.x, T_world_laser.y, self.height_m
        a = self.angles + T_world_laser.yaw
        # float64 cosines and sines rounded to float32 on assignment: the
        # values ``np.stack(...).astype(np.float32)`` gave (z stays 0)
        self._dirs[:, 0] = np.cos(a)
        self._dirs[:, 1] = np.sin(a)
        rmax = self.cfg.range_max_m
        cast = self.system.raycast
        # one PhysX raycast a beam (SAPIEN has no batched one): iterating
        # the rows and filling a list is the cheapest Python here
        out = [math.inf] * self.cfg.beams
        i = 0
        for direction in self._dir_rows:
            hit = cast(origin, direction, rmax)
            if hit is not None:
                out[i] = hit.distance
            i += 1
        return np.array(out, dtype=float)

    def scan(self, T_world_base: Pose2D, stamp_s: float) -> LaserScan:
        ranges = self.true_ranges(T_world_base.compose(self.T_base_laser))
        finite = np.isfinite(ranges)
        returns = ranges[finite]
        if self.cfg.noise_std_m > 0:
            returns += self.rng.normal(0.0, self.cfg.noise_std_m, len(returns))
        ranges[finite] = np.clip(returns, self.cfg.range_min_m, self.cfg.range_max_m)
        return LaserScan(
            stamp_s,
            self.angle_min,
            self.increment,
            self.cfg.range_min_m,
            self.cfg.range_max_m,
            ranges,
            self.T_base_laser,
        )
