"""plan_route: an A* route from the pose estimate to a goal.

The goal is a named place of the site (a table -> its approach pose, or a
location such as ``home``) or an explicit ``{x, y, yaw}`` (metres,
radians; ``yaw_deg`` for degrees). The map is inflated by the footprint's
circumscribed radius plus ``margin_m``; passages narrower than that but
wider than the footprint's width plus ``narrow_margin_m`` are allowed at a
cost (``narrow_cost``), so a crate that narrows a corridor does not close it; obstacles that follow_path saw
(``map_obstacles``) are merged in, so a replan goes around them; the
blackboard list is the truth (a mission that clears it clears the grid).
"""

from __future__ import annotations

import importlib
import math
from typing import TYPE_CHECKING

from reparto.framework.skill import POSE_FIELDS, Param, Port, Skill, Status
from reparto.framework.world import Pose2D

from .lib.places import resolve_pose

if TYPE_CHECKING:
    from .lib.grid_planner import GridPlanner  # imported where used: numba is for runs only


def footprint_radius_m(footprint_xy_m: tuple[float, float]) -> float:
    """Circumscribed radius of a rectangular footprint centred on the base."""
    return 0.5 * math.hypot(*footprint_xy_m)


class PlanRoute(Skill):
    """Plan a collision-free route to a goal on the inflated map."""

    name = "plan_route"
    params = {
        "goal": Param(
            (str, dict), doc="a site location or table name, or {x, y, yaw}", refers="location", fields=POSE_FIELDS
        ),
        "margin_m": Param(float, 0.05, "clearance kept beyond the footprint radius", min=0.0, max=1.0, unit="m"),
        "radius_m": Param(
            float,
            0.0,
            "robot radius for inflation; 0: circumscribed radius of the footprint",
            min=0.0,
            max=2.0,
            unit="m",
        ),
        "narrow_passages": Param(
            bool,
            True,
            "allow passages narrower than the footprint's circle but wider than its width (the base faces along the route there)",
        ),
        "narrow_margin_m": Param(
            float, 0.06, "narrow passages: clearance kept beyond half the footprint width", min=0.0, max=1.0, unit="m"
        ),
        "narrow_cost": Param(
            float, 10.0, "narrow passages: extra cost factor per metre driven in them", min=0.0, max=1000.0
        ),
        "contact_radius_m": Param(
            float,
            0.0,
            "start/goal may be this close to obstacles (joined straight to the free space); 0: half the footprint width + 2 cm",
            min=0.0,
            max=2.0,
            unit="m",
        ),
    }
    reads = {
        "robot_pose_est": Port(Pose2D, "start of the route"),
        "map_obstacles": Port(None, "K x 2 world points seen by the laser that the map lacks", optional=True),
    }
    writes = {
        "route": Port(list, "list of Pose2D from the start to the goal (goal yaw last)", kind="route"),
        "route_goal": Port(None, "the goal as given (name or pose)"),
    }
    failures = {
        "unknown_goal": "`goal` is not a site location, a table or a pose",
        "no_estimate": "`robot_pose_est` is not set (localize first)",
        "start_in_obstacle": "the start is off the map or touches an obstacle (recorded ones included)",
        "no_path": "the goal is off the map, in an obstacle or not connected to the start",
    }

    def setup_skill(self) -> None:
        self.planner: GridPlanner | None = None

    @classmethod
    def preload(cls) -> None:
        importlib.import_module(
            ".lib.grid_planner", __package__
        ).warm_up()  # numba and its kernels, before the first tick

    def _planner(self) -> GridPlanner:
        if self.planner is None:
            self.planner = planner_for(self.world.site().map, self.world.robot().footprint_xy_m, self.p)
        return self.planner

    def on_tick(self) -> Status:
        site = self.world.site()
        goal = resolve_pose(site, self.p.goal)
        if goal is None:
            known = ", ".join(sorted(set(site.locations) | set(site.tables)))
            return self.fail("unknown_goal", f"{self.p.goal!r} is not a site location ({known}) or {{x, y, yaw}}")
        start = self.bb_get("robot_pose_est")
        if start is None:
            return self.fail("no_estimate", "robot_pose_est is not set (localize first)")
        planner = self._planner()
        before = planner.unmapped_cells
        extra = planner.set_obstacles(self.bb_get("map_obstacles"))
        if extra != before:
            self.log(f"planning grid: {extra} cells of unmapped obstacles (was {before})")
        result = planner.plan(start, goal)
        if result.reason is not None:
            return self.fail(result.reason, result.detail)
        self.bb_set("route", result.route)
        self.bb_set("route_goal", self.p.goal)
        self.feedback_message = f"{len(result.route)} waypoints, {result.cost_m:.2f} m"
        return Status.SUCCESS


def planner_for(occ, footprint_xy_m: tuple[float, float], p=None) -> GridPlanner:
    """The planner plan_route uses on map ``occ`` for a base of that
    footprint, with the skill's parameters ``p`` (attributes named as in
    :attr:`PlanRoute.params`; None: the defaults). Benchmarks measure
    this very planner."""
    from .lib.grid_planner import GridPlanner  # numba: for runs only

    if p is None:
        from types import SimpleNamespace

        p = SimpleNamespace(**{k: v.default for k, v in PlanRoute.params.items() if k != "goal"})
    r = (p.radius_m or footprint_radius_m(footprint_xy_m)) + p.margin_m
    contact = p.contact_radius_m or 0.5 * min(footprint_xy_m) + 0.02
    narrow = 0.5 * min(footprint_xy_m) + p.narrow_margin_m if p.narrow_passages else None
    return GridPlanner(occ, r, contact, narrow_radius_m=narrow, narrow_cost=p.narrow_cost)
