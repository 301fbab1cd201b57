"""follow_path: drive the mecanum base along ``route`` on the pose estimate.

A holonomic carrot follower (:mod:`.lib.path_tracking`) with speed and
acceleration limits ends at the goal pose within ``goal_tol_m`` /
``goal_tol_deg`` of the estimate. Every new laser scan is checked for
points the map does not have lying on the route ahead, within the stopping
distance plus ``watch_m``: the base stops, the points are appended to
``map_obstacles`` (plan_route merges them) and the skill fails with
``path_blocked`` so the mission can replan. Points near obstacles already
in ``map_obstacles`` do not count again: the replanned route knows them.

The base turns toward its travel heading only as far as its footprint
rectangle keeps ``footprint_clearance_m`` from the map's obstacles and the
recorded ones (:mod:`.lib.footprint`): in a passage the planner's circle
does not fit, a heading along a slanted segment would put a corner into the
wall; the holonomic base drives on facing the way it safely can.

The base not moving as commanded (:mod:`.lib.motion_watch`) stops it too:
laser points inside the footprint (plus ``contact_margin_m``) on the side it
moves toward fail the skill with ``collision``; scans that show less than
half the motion the odometry claims over ``stall_window_s`` fail it with
``stalled`` (the wheels turn, the base does not: odometry, and the estimate
with it, would run away).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from reparto.framework.skill import Param, Port, Skill, Status
from reparto.framework.world import BodyTwist, Pose2D

from .lib import footprint as fp
from .lib import motion_watch as mw
from .lib import path_tracking as pt


class FollowPath(Skill):
    """Follow the planned route to its final pose."""

    name = "follow_path"
    params = {
        "max_speed_m_s": Param(float, 0.4, "translation speed limit", min=0.01, max=1.0, unit="m/s"),
        "max_accel_m_s2": Param(float, 0.6, "translation acceleration limit", min=0.05, max=5.0, unit="m/s^2"),
        "max_yaw_rate_rad_s": Param(float, 1.0, "rotation speed limit", min=0.05, max=3.0, unit="rad/s"),
        "goal_tol_m": Param(float, 0.02, "arrival tolerance on the estimate, position", min=0.001, max=1.0, unit="m"),
        "goal_tol_deg": Param(float, 1.0, "arrival tolerance on the estimate, heading", min=0.05, max=45.0, unit="deg"),
        "lookahead_m": Param(float, 0.15, "carrot distance along the route", min=0.05, max=3.0, unit="m"),
        "watch_m": Param(
            float, 0.5, "obstacle watch beyond the stopping distance and the body front", min=0.0, max=5.0, unit="m"
        ),
        "unmapped_dist_m": Param(
            float, 0.15, "a laser point this far from any mapped obstacle is new", min=0.02, max=2.0, unit="m"
        ),
        "side_margin_m": Param(
            float,
            0.05,
            "a new point counts when within half the footprint width plus this of the route (keep it under plan_route's narrow_margin_m, or a route squeezed past an obstacle is blocked by it again)",
            min=0.0,
            max=1.0,
            unit="m",
        ),
        "min_points": Param(int, 3, "new points on the route needed to call it blocked", min=1, max=100),
        "timeout_s": Param(float, 120.0, "give up after this long", min=0.1, unit="s"),
        "turn_in_place_rad": Param(
            float,
            0.6,
            "turn in place (no translation) while the heading error exceeds this; full speed under half of it; a route vertex turning more is a stop (0: off)",
            min=0.0,
            max=3.2,
            unit="rad",
        ),
        "contact_margin_m": Param(
            float,
            0.01,
            "laser points this close to the footprint, on the side the base moves toward, are a collision",
            min=0.0,
            max=0.2,
            unit="m",
        ),
        "contact_points": Param(int, 3, "points needed to call it a collision", min=1, max=100),
        "footprint_clearance_m": Param(
            float,
            0.04,
            "the base turns toward its travel heading only as far as its footprint keeps this from the map's and the recorded obstacles (0: off)",
            min=0.0,
            max=0.5,
            unit="m",
        ),
        "stall_window_s": Param(
            float,
            1.0,
            "stall check: compare scans this far apart with the odometry's motion between them (0: off)",
            min=0.0,
            max=10.0,
            unit="s",
        ),
    }
    reads = {
        "route": Port(list, "list of Pose2D from plan_route"),
        "robot_pose_est": Port(Pose2D, "the pose estimate the controller drives on"),
        "localized": Port(bool, "False: the estimator is lost", optional=True),
        "map_obstacles": Port(None, "obstacle points already known", optional=True),
    }
    writes = {
        "map_obstacles": Port(
            None, "K x 2 world points of obstacles the map lacks (appended)", kind="recorded_obstacles"
        ),
        "distance_remaining_m": Port(float, "route length left, metres"),
    }
    failures = {
        "no_route": "the blackboard has no route (plan first)",
        "lost": "`localized` is False or there is no pose estimate (localize again, replan)",
        "path_blocked": "an unmapped obstacle on the route ahead, recorded in `map_obstacles` (replan)",
        "collision": "laser points inside the footprint where the base moves (replan; re-localize if lost)",
        "stalled": "the scans show under half the odometry's motion (replan; re-localize if lost)",
        "timeout": "`timeout_s` passed before the goal",
    }

    def setup_skill(self) -> None:
        self._dist = None

    @classmethod
    def preload(cls) -> None:
        mw.warm_up()  # the stall check's and the heading guard's compiled kernels, loaded before the first tick
        fp.warm_up()

    def _map_distance(self) -> np.ndarray:
        if self._dist is None:
            m = self.world.site().map
            self._dist = (
                cv2.distanceTransform((~m.occupied).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
                * m.resolution_m
            )
        return self._dist

    def on_start(self) -> None:
        route = self.bb_get("route")
        self.tracker = None
        if route:
            cfg = pt.TrackerConfig(
                max_speed_m_s=self.p.max_speed_m_s,
                max_accel_m_s2=self.p.max_accel_m_s2,
                max_yaw_rate_rad_s=self.p.max_yaw_rate_rad_s,
                lookahead_m=self.p.lookahead_m,
                goal_tol_m=self.p.goal_tol_m,
                goal_tol_yaw_rad=math.radians(self.p.goal_tol_deg),
                turn_in_place_rad=self.p.turn_in_place_rad,
            )
            self.tracker = pt.PathTracker(list(route), cfg)
            if self.p.footprint_clearance_m > 0.0:
                occ = self.world.site().map
                dist = fp.obstacle_distance_m(occ, self.bb_get("map_obstacles"))
                self.tracker.heading_guard = fp.HeadingGuard(
                    occ, dist, tuple(self.world.robot().footprint_xy_m), self.p.footprint_clearance_m
                )
        self.t0 = self.world.time_s()
        self.t_prev = self.t0
        self.last_scan_stamp = None
        robot = self.world.robot()
        self.footprint_xy_m = tuple(robot.footprint_xy_m)
        self.front_m = 0.5 * robot.footprint_xy_m[0]
        self.half_width_m = 0.5 * robot.footprint_xy_m[1]
        self.stall = (
            mw.StallWatch(mw.StallConfig(window_s=self.p.stall_window_s)) if self.p.stall_window_s > 0 else None
        )
        self.twist = BodyTwist()

    def _new_scan(self):
        scan = self.world.laser_scan()
        if scan is None or scan.stamp_s == self.last_scan_stamp:
            return None
        self.last_scan_stamp = scan.stamp_s
        return scan

    def _not_moving(self, scan) -> tuple[str, str] | None:
        """``(reason, detail)`` when the base touches something it moves
        toward, or does not move as the odometry says."""
        pts = mw.scan_points_base(scan.ranges_m, scan.angles_rad, scan.T_base_laser, scan.range_min_m, scan.range_max_m)
        inside = pts[mw.inside_footprint(pts, self.footprint_xy_m, self.p.contact_margin_m)]
        tw = self.twist
        if abs(tw.wz) < 0.1:  # translating: only what lies on the side it moves toward
            inside = inside[inside @ np.array([tw.vx, tw.vy]) > 0.0]
        if len(inside) >= self.p.contact_points:
            c = inside.mean(axis=0)
            return (
                "collision",
                f"{len(inside)} laser points inside the footprint, around ({c[0]:.2f}, {c[1]:.2f}) m in the base frame",
            )
        if self.stall is not None and self.stall.update(scan.stamp_s, self.world.odometry().pose, pts):
            chk = self.stall.last
            moved = math.hypot(chk.odom_motion.x, chk.odom_motion.y)
            return "stalled", (
                f"the scans show {chk.fraction:.0%} of the {moved:.2f} m / {math.degrees(chk.odom_motion.yaw):.0f} deg "
                f"the odometry moved in {self.p.stall_window_s:.1f} s"
            )
        return None

    def _blocked(self, pose: Pose2D, scan) -> np.ndarray | None:
        if scan is None:
            return None
        pts = pt.scan_points_world(
            pose, scan.ranges_m, scan.angles_rad, scan.T_base_laser, scan.range_min_m, scan.range_max_m
        )
        if len(pts) == 0:
            return None
        new = pts[pt.unmapped(pts, self.world.site().map, self._map_distance(), self.p.unmapped_dist_m)]
        known = self.bb_get("map_obstacles")
        if len(new) and known is not None and len(known):
            # already recorded (and planned around): not a reason to stop again
            new = new[pt.far_from_points(new, np.asarray(known, dtype=float).reshape(-1, 2), self.p.unmapped_dist_m)]
        if len(new) == 0:
            return None
        speed = float(np.hypot(*self.tracker.v_world))
        ahead = pt.stopping_distance_m(speed, self.p.max_accel_m_s2) + self.front_m + self.p.watch_m
        on_route = pt.points_on_route_ahead(
            new, self.tracker.pts, self.tracker.s, ahead, self.half_width_m + self.p.side_margin_m
        )
        if int(on_route.sum()) >= self.p.min_points:
            return new[on_route]
        return None

    def on_tick(self) -> Status:
        if self.tracker is None:
            return self.fail("no_route", "the blackboard has no route (plan_route first)")
        if self.bb_get("localized", True) is False:
            self.world.set_base_twist(BodyTwist())
            return self.fail("lost", "the pose estimate is not localized")
        pose = self.bb_get("robot_pose_est")
        if pose is None:
            return self.fail("lost", "robot_pose_est is not set")
        now = self.world.time_s()
        if now - self.t0 > self.p.timeout_s:
            self.world.set_base_twist(BodyTwist())
            return self.fail("timeout", f"{self.tracker.remaining_m():.2f} m left after {self.p.timeout_s:.0f} s")
        scan = self._new_scan()
        fault = self._not_moving(scan) if scan is not None else None
        if fault is not None:
            self.world.set_base_twist(BodyTwist())
            return self.fail(*fault)
        blocked = self._blocked(pose, scan)
        if blocked is not None:
            self.world.set_base_twist(BodyTwist())
            known = self.bb_get("map_obstacles")
            merged = (
                blocked
                if known is None or len(known) == 0
                else np.vstack([np.asarray(known, dtype=float).reshape(-1, 2), blocked])
            )
            self.bb_set("map_obstacles", merged)
            c = blocked.mean(axis=0)
            return self.fail(
                "path_blocked", f"{len(blocked)} unmapped laser points on the route near ({c[0]:.2f}, {c[1]:.2f})"
            )
        dt = max(1e-3, now - self.t_prev) if now > self.t_prev else 0.05
        self.t_prev = now
        twist = self.tracker.command(pose, dt)
        self.world.set_base_twist(twist)
        self.twist = twist
        remaining = self.tracker.remaining_m()
        self.bb_set("distance_remaining_m", remaining)
        self.feedback_message = f"{remaining:.2f} m remaining"
        if self.tracker.done:
            return Status.SUCCESS
        return Status.RUNNING

    def on_stop(self, new_status: Status) -> None:
        self.world.set_base_twist(BodyTwist())
