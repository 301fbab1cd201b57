"""The laser's raycast arguments, filled in place, are the values the code
before computed anew every scan (a fake PhysX system records them)."""

import math

import numpy as np
from reparto.framework.sim.laser import Laser, LaserConfig
from reparto.framework.world import Pose2D


class _Hit:
    def __init__(self, distance: float):
        self.distance = distance


class _RecordingSystem:
    """Records every raycast's arguments (copied: the laser reuses its
    buffers); a ray hits at a distance that depends on its direction, except
    those pointing to negative y (no return)."""

    def __init__(self):
        self.calls: list[tuple[np.ndarray, np.ndarray, float]] = []

    def raycast(self, origin, direction, distance):
        self.calls.append((np.array(origin), np.array(direction), distance))
        if direction[1] < 0:
            return None
        return _Hit(float(1.0 + direction[0] + 0.5 * origin[0]))


def _args_before(laser: Laser, T_world_laser: Pose2D) -> tuple[np.ndarray, np.ndarray]:
    """The origin and directions as the code before built them."""
    origin = np.array([T_world_laser.x, T_world_laser.y, laser.height_m], dtype=np.float32)
    a = laser.angles + T_world_laser.yaw
    dirs = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1).astype(np.float32)
    return origin, dirs


def test_raycast_arguments_bit_for_bit_as_before():
    rng = np.random.default_rng(7)
    system = _RecordingSystem()
    cfg = LaserConfig()
    laser = Laser(system, cfg, Pose2D(0.2, 0.0, 0.0), 0.12, np.random.default_rng(0))
    for _ in range(20):
        T = Pose2D(*rng.uniform(-5.0, 5.0, 2), rng.uniform(-4.0, 4.0))
        system.calls.clear()
        ranges = laser.true_ranges(T)
        origin, dirs = _args_before(laser, T)
        assert len(system.calls) == cfg.beams
        for i, (o, d, rmax) in enumerate(system.calls):
            assert o.dtype == np.float32 and d.dtype == np.float32 and d.shape == (3,)
            assert o.tobytes() == origin.tobytes()
            assert d.tobytes() == dirs[i].tobytes()
            assert rmax == cfg.range_max_m
        expected = [math.inf if d[1] < 0 else float(1.0 + d[0] + 0.5 * origin[0]) for d in dirs]
        assert ranges.tolist() == expected
