"""Wheel odometry: integrate the encoders through the mecanum forward
kinematics, with wheel slip, so the estimate drifts like a real base.

Noise model (all from the backend's seeded generator): each wheel's rotation
measured over one update is its true rotation times ``1 + e``, ``e ~
N(0, slip_std)`` drawn per wheel per update (random slip), times a fixed
per-wheel scale ``1 + b``, ``b ~ N(0, radius_bias_std)`` drawn once per run
(a wheel radius that is not quite the nominal one: systematic drift).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world import BodyTwist, Odometry, Pose2D
from .mecanum import MecanumGeometry, integrate_pose


@dataclass(frozen=True)
class OdometryNoise:
    """Relative std of a wheel's measured rotation per update, and of each
    wheel's radius (drawn once per run)."""

    slip_std: float = 0.02
    radius_bias_std: float = 0.003


class WheelOdometry:
    """Integrates encoder readings (rad) into a pose in the ``odom`` frame."""

    def __init__(self, geometry: MecanumGeometry, noise: OdometryNoise, rng: np.random.Generator):
        self.geometry = geometry
        self.noise = noise
        self.rng = rng
        self.scale = 1.0 + rng.normal(0.0, noise.radius_bias_std, 4) if noise.radius_bias_std > 0 else np.ones(4)
        self.pose = Pose2D(0.0, 0.0, 0.0)
        self.twist = BodyTwist()
        self.last_encoders: np.ndarray | None = None
        self.stamp_s = 0.0
        self._F = geometry.forward_matrix()

    def update(self, encoders_rad: np.ndarray, stamp_s: float) -> None:
        """Advance with the encoder angles (FL, FR, RL, RR) read at ``stamp_s``."""
        enc = np.asarray(encoders_rad, dtype=float)
        if self.last_encoders is None:
            self.last_encoders, self.stamp_s = enc.copy(), stamp_s
            return
        dphi = (enc - self.last_encoders) * self.scale
        if self.noise.slip_std > 0:
            dphi = dphi * (1.0 + self.rng.normal(0.0, self.noise.slip_std, 4))
        dx, dy, dyaw = self._F @ dphi
        self.pose = integrate_pose(self.pose, dx, dy, dyaw)
        dt = stamp_s - self.stamp_s
        if dt > 0:
            self.twist = BodyTwist(dx / dt, dy / dt, dyaw / dt)
        self.last_encoders, self.stamp_s = enc.copy(), stamp_s

    def reading(self) -> Odometry:
        return Odometry(self.stamp_s, self.pose, self.twist)
