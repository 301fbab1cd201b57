"""The SAPIEN youBot backend (see :mod:`.backend`).

SAPIEN is imported with :mod:`.backend`, on first use of
:func:`make_backend` or of a backend class, not with this package: the
validator reads :data:`BACKEND_OPTIONS` without starting the simulator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..errors import Diagnostic, InputError
from ..world import Pose2D
from .laser import LaserConfig
from .odometry import OdometryNoise
from .options import WORLD_OPTIONS, DriveGains, check_options

BACKEND_OPTIONS = {k: p.doc + (f" [{p.unit}]" if p.unit else "") for k, p in WORLD_OPTIONS.items() if k != "start"}
"""Options of :func:`make_backend` and their meaning (typed in :data:`WORLD_OPTIONS`)."""

if TYPE_CHECKING:
    from .backend import SimBackend, SimTruth

_BACKEND_NAMES = ("SimBackend", "SimTruth")


def __getattr__(name: str):
    """``from reparto.framework.sim import SimBackend`` imports SAPIEN only then."""
    if name in _BACKEND_NAMES:
        from . import backend

        return getattr(backend, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BACKEND_OPTIONS",
    "WORLD_OPTIONS",
    "make_backend",
    "SimBackend",
    "SimTruth",
    "LaserConfig",
    "OdometryNoise",
    "DriveGains",
]


def make_backend(scene, seed: int, start: str | Pose2D = "home", **options) -> SimBackend:
    """Build the simulated youBot in ``scene`` (a Scene or a path to one).

    ``start``: a location name, a Pose2D, or ``"random"`` (collision-free,
    drawn from ``seed``). Options: ``laser_beams``, ``laser_rate_hz``,
    ``laser_noise_std_m``, ``laser_range_max_m``, ``odom_slip_std``,
    ``odom_radius_bias_std``, ``physics_hz``, ``camera_size`` (w, h),
    ``gains`` (DriveGains or a mapping of its fields); each is checked
    against :data:`WORLD_OPTIONS` (an :class:`InputError` when wrong).
    """
    from ..scene import Scene, load_scene
    from .backend import SimBackend

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    problems = check_options({k: v for k, v in options.items() if not (k == "gains" and isinstance(v, DriveGains))})
    if problems:
        raise InputError(
            [
                Diagnostic(
                    str(scene.path),
                    1,
                    1,
                    f"world option '{k}': {why}",
                    "known: " + ", ".join(BACKEND_OPTIONS) if why.startswith("unknown") else None,
                )
                for k, why in problems
            ]
        )
    d = LaserConfig()
    laser = LaserConfig(
        beams=int(options.get("laser_beams", d.beams)),
        fov_rad=d.fov_rad,
        range_min_m=d.range_min_m,
        range_max_m=float(options.get("laser_range_max_m", d.range_max_m)),
        rate_hz=float(options.get("laser_rate_hz", d.rate_hz)),
        noise_std_m=float(options.get("laser_noise_std_m", d.noise_std_m)),
    )
    on = OdometryNoise()
    odom = OdometryNoise(
        slip_std=float(options.get("odom_slip_std", on.slip_std)),
        radius_bias_std=float(options.get("odom_radius_bias_std", on.radius_bias_std)),
    )
    kw: dict[str, Any] = {}
    if "camera_size" in options:
        kw["camera_size"] = tuple(options["camera_size"])
    if "gains" in options:
        g = options["gains"]
        kw["gains"] = g if isinstance(g, DriveGains) else DriveGains(**{k: float(v) for k, v in g.items()})
    return SimBackend(
        scene, seed, start, laser=laser, odometry_noise=odom, physics_hz=float(options.get("physics_hz", 200.0)), **kw
    )
