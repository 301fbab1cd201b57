"""The simulated world's options (a mission's ``world:`` section), declared
like skill parameters: type, default, range, unit.

One table serves every checker: ``reparto validate`` and ``reparto run``
check a mission's ``world:`` against it (errors at the mission's line), the
JSON Schema is generated from it, and :func:`~reparto.framework.sim.make_backend`
checks the options it is given with it. Nothing here imports the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..skill import POSE_FIELDS, Param
from . import youbot as yb
from .laser import LaserConfig
from .odometry import OdometryNoise


@dataclass(frozen=True)
class DriveGains:
    """PD gains of the PhysX joint drives (SI: N/m, N s/m, N m/rad ...)."""

    base_damping: float = 2.0e4
    base_force_limit: float = 2.0e3
    yaw_damping: float = 2.0e3
    yaw_force_limit: float = 5.0e2
    arm_stiffness: float = 400.0
    arm_damping: float = 40.0
    arm_force_limit: float = 30.0
    finger_stiffness: float = 400.0
    finger_damping: float = 10.0
    finger_force_limit: float = 8.0


DEFAULT_PHYSICS_HZ = 200.0

_LASER, _ODOM = LaserConfig(), OdometryNoise()

WORLD_OPTIONS: dict[str, Param] = {
    "start": Param(
        (str, dict),
        "home",
        "start pose: a location name, 'random', or {x, y, yaw} (m, m, rad)",
        refers="location",
        fields=POSE_FIELDS,
    ),
    "laser_beams": Param(int, _LASER.beams, "number of laser beams over 240 deg", min=2, max=4000),
    "laser_rate_hz": Param(float, _LASER.rate_hz, "laser scan rate", min=1.0, max=100.0, unit="Hz"),
    "laser_noise_std_m": Param(float, _LASER.noise_std_m, "Gaussian range noise std", min=0.0, max=1.0, unit="m"),
    "laser_range_max_m": Param(float, _LASER.range_max_m, "maximum range", min=0.5, max=50.0, unit="m"),
    "odom_slip_std": Param(
        float, _ODOM.slip_std, "relative std of each wheel's rotation per odometry update", min=0.0, max=0.5
    ),
    "odom_radius_bias_std": Param(
        float, _ODOM.radius_bias_std, "relative std of each wheel's radius error, drawn once", min=0.0, max=0.2
    ),
    "physics_hz": Param(
        float,
        DEFAULT_PHYSICS_HZ,
        "PhysX substep rate: a whole multiple of the tick rate",
        min=10.0,
        max=5000.0,
        unit="Hz",
    ),
    "camera_size": Param(
        list,
        list(yb.CAMERA_SIZE_PX),
        "wrist camera [width, height]",
        unit="px",
        items=Param(int, min=16, max=4096),
        length=2,
    ),
    "gains": Param(
        dict,
        {},
        "PD gains of the joint drives, any of: " + ", ".join(f.name for f in fields(DriveGains)),
        fields={f.name: Param(float, f.default, min=0.0, max=1.0e9) for f in fields(DriveGains)},
    ),
}
"""Every world option with its type, default, range and unit."""


def substeps_per_tick(physics_hz: float, tick_hz: float) -> int | None:
    """How many physics substeps one tick takes, or None when ``physics_hz``
    is not a whole multiple of ``tick_hz`` (the world's clock would drift
    from mission time)."""
    ratio = physics_hz / tick_hz
    n = round(ratio)
    return n if n >= 1 and abs(ratio - n) <= 1e-9 * max(1.0, ratio) else None


def check_options(options: dict) -> list[tuple[str, str]]:
    """``(option, problem)`` for each unknown or invalid option."""
    out = []
    for key, value in options.items():
        param = WORLD_OPTIONS.get(key)
        problem = "unknown world option" if param is None else param.check(value)
        if problem:
            out.append((key, problem))
    return out
