"""Goals and start poses given by name: a mission names a site location
(``home``), a table (its approach pose) or writes ``{x, y, yaw}``. Shared by
the skills that take a pose parameter (localize_global's ``initial_pose``,
plan_route's ``goal``)."""

from __future__ import annotations

import math

from reparto.framework.world import Pose2D

__all__ = ["resolve_pose"]


def resolve_pose(site, value) -> Pose2D | None:
    """A site location name, a table name (its approach pose) or a mapping
    ``{x, y, yaw}`` (metres, radians; or ``yaw_deg``) -> Pose2D in the world
    frame; None when it names nothing of the site or is malformed."""
    if isinstance(value, str):
        if value in site.locations:
            return site.locations[value]
        if value in site.tables:
            return site.tables[value].approach
        return None
    if isinstance(value, dict) and {"x", "y"} <= set(value):
        try:
            yaw = math.radians(float(value["yaw_deg"])) if "yaw_deg" in value else float(value.get("yaw", 0.0))
            return Pose2D(float(value["x"]), float(value["y"]), yaw)
        except (TypeError, ValueError):
            return None
    return None
