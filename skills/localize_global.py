"""localize_global: find the robot on the map with Monte Carlo localization,
then keep tracking it for the rest of the mission.

``global`` mode spreads particles over all free space and moves the robot
while the cloud is ambiguous: a full turn in place, then a slow wander
toward open space seen by the laser (a static robot in a symmetric room
cannot tell where it is). ``local`` mode starts from a known pose (a site
location such as ``home`` or ``{x, y, yaw}``) and does not move.

On convergence the skill starts the ``pose_estimator`` service: every tick
it applies the odometry increment, and on every new scan the sensor update,
and writes ``robot_pose_est``, ``robot_pose_cov``, ``particles`` and
``localized`` (False once the cloud spreads out again: lost). The
obstacles other skills recorded in ``map_obstacles`` count as mapped for
the filter, and beams that end beside them on nothing known are left out
(docs/architecture.md, "Localization explains the obstacles the robot
recorded").
"""

from __future__ import annotations

import importlib
import math
from typing import TYPE_CHECKING

import numpy as np
from reparto.framework.skill import POSE_FIELDS, Param, Port, Skill, Status
from reparto.framework.world import BodyTwist, Pose2D

from .lib.places import resolve_pose

if TYPE_CHECKING:
    from .lib import mcl  # imported where used: numba's import is for runs only, not 'reparto validate'


def wander_twist(
    ranges: np.ndarray,
    angles: np.ndarray,
    T_base_laser: Pose2D,
    speed_m_s: float,
    yaw_rate_rad_s: float,
    front_m: float,
    half_width_m: float,
) -> BodyTwist:
    """Drive forward toward the most open direction the laser sees, slowing
    with the free distance straight ahead of the body (``front_m`` from the
    base centre to its front, ``half_width_m``: the robot's footprint);
    turn in place when the way ahead is closed. Pure function of one scan."""
    r = np.where(np.isfinite(ranges), ranges, 6.0)
    # free distance in front of the body rectangle
    lx = T_base_laser.x + r * np.cos(angles + T_base_laser.yaw)
    ly = T_base_laser.y + r * np.sin(angles + T_base_laser.yaw)
    ahead = (lx > front_m) & (np.abs(ly) < half_width_m + 0.12)
    front_clear = float(lx[ahead].min() - front_m) if ahead.any() else 6.0
    # most open direction: widest smoothed range, restricted to +-90 deg
    k = max(1, len(r) // 16)
    smooth = np.convolve(r, np.ones(k) / k, mode="same")
    fwd = np.abs(angles + T_base_laser.yaw) < math.pi / 2
    target = float((angles + T_base_laser.yaw)[fwd][np.argmax(smooth[fwd])]) if fwd.any() else 0.0
    if front_clear < 0.35:
        return BodyTwist(0.0, 0.0, math.copysign(yaw_rate_rad_s, target if abs(target) > 1e-3 else 1.0))
    v = speed_m_s * float(np.clip((front_clear - 0.35) / 0.8, 0.0, 1.0))
    w = float(np.clip(1.5 * target, -yaw_rate_rad_s, yaw_rate_rad_s))
    return BodyTwist(v, 0.0, w)


class PoseEstimator:
    """The filter plus its bookkeeping against the World. ``step()`` is what
    runs every tick.

    The filter only runs when a new scan arrives (the laser is slower than
    the tick): the odometry increment since the last update is applied in
    one prediction, then the scan corrects it. Between scans the reported
    pose is the last estimate moved on by the odometry since
    (``T_world_odom (+) odom``, as ROS' amcl publishes it), which costs one
    pose composition instead of a pass over every particle.

    Lost: the main cluster holds under half the weight, or the scan has
    fitted the map badly at the estimate (under ``lost_fit`` of the beams
    within ``fit_tol_m`` of a mapped obstacle) for ``lost_scans`` scans in
    a row, the sign of a kidnapping that leaves a tight but wrong cloud.

    Occlusion (:meth:`explained_beams`): beams ending within
    ``occlusion_near_m`` of a recorded obstacle but on nothing known are
    left out while the cloud is tighter than ``occlusion_spread_m``, unless
    they are more than ``max_occluded`` (a fraction) of the scan.
    """

    def __init__(
        self,
        world,
        pf: mcl.ParticleFilter,
        beams: int,
        lost_fit: float = 0.5,
        lost_scans: int = 5,
        fit_tol_m: float = 0.1,
        occlusion_near_m: float = 0.6,
        occlusion_spread_m: float = 0.3,
        max_occluded: float = 0.5,
    ):
        self.world = world
        self.pf = pf
        self.beams = beams
        self.lost_fit = lost_fit
        self.lost_scans = lost_scans
        self.fit_tol_m = fit_tol_m
        self.odom_at_update = world.odometry().pose
        self.T_world_odom: Pose2D | None = None
        self.last_scan_stamp: float | None = None
        self.last_scan = None
        self.fit = 1.0
        self.bad_fits = 0
        self.occlusion_near_m = occlusion_near_m
        self.occlusion_spread_m = occlusion_spread_m
        self.max_occluded = max_occluded
        self.known = None
        """Optional callable returning ``K x 2`` world points of known
        unmapped obstacles (the skill reads them from the blackboard)."""

    def step(self) -> bool:
        """The filter update when a new scan is there; returns whether one
        happened."""
        from .lib import mcl

        scan = self.world.laser_scan()
        if scan is None or scan.stamp_s == self.last_scan_stamp:
            return False
        odom = self.world.odometry().pose
        self.pf.predict(mcl.relative_motion(self.odom_at_update, odom))
        self.odom_at_update = odom
        self.last_scan_stamp = scan.stamp_s
        self.last_scan = scan
        sel = mcl.select_beams(len(scan.ranges_m), self.beams)
        bx, by = mcl.scan_endpoints_base(
            scan.ranges_m[sel], scan.angles_rad[sel], scan.T_base_laser, scan.range_min_m, scan.range_max_m
        )
        known = self.known_obstacles()
        self.pf.set_known_obstacles(known)
        keep = self.explained_beams(odom, bx, by)
        if keep is not None:
            bx, by = bx[keep], by[keep]
        self.pf.correct(bx, by)
        est, _ = self.pf.estimate()
        self.T_world_odom = est.compose(odom.inverse())
        self.fit = mcl.scan_fit(self.pf.field, est, bx, by, self.fit_tol_m, known)
        self.bad_fits = self.bad_fits + 1 if self.fit < self.lost_fit else 0
        return True

    def explained_beams(self, odom: Pose2D, bx: np.ndarray, by: np.ndarray) -> np.ndarray | None:
        """Mask of the beams the update uses, or None for all of them: with
        recorded obstacles and a cloud that tracks (tighter than
        ``occlusion_spread_m``), the beams that end near a recorded obstacle
        yet on none at the predicted pose (:func:`mcl.occluded_beams`: the
        unrecorded faces of an unmapped object) are left out -- unless that
        is more than ``max_occluded`` of them, when the pose rather than the
        scan is wrong."""
        from .lib import mcl

        pf = self.pf
        if pf.near_known_m is None or len(bx) == 0 or self.T_world_odom is None:
            return None
        if pf.spread()[0] > self.occlusion_spread_m:
            return None
        occluded = mcl.occluded_beams(
            pf.near_known_m, pf.field, self.T_world_odom.compose(odom), bx, by, self.occlusion_near_m, self.fit_tol_m
        )
        n = int(occluded.sum())
        if n == 0 or n > self.max_occluded * len(bx):
            return None
        return ~occluded

    def known_obstacles(self):
        """Obstacles the map lacks that follow_path recorded (they explain
        beams too); None when there are none."""
        return self.known() if self.known is not None else None

    def pose(self) -> Pose2D:
        """The current estimate, world frame: the last filter estimate moved
        on by the odometry since."""
        if self.T_world_odom is None:
            est, _ = self.pf.estimate()
            self.T_world_odom = est.compose(self.odom_at_update.inverse())
        return self.T_world_odom.compose(self.world.odometry().pose)

    def lost(self) -> bool:
        """See the class docstring."""
        return self.pf.cluster_weight() < 0.5 or self.bad_fits >= self.lost_scans


class LocalizeGlobal(Skill):
    """Monte Carlo localization (global or local); keeps tracking after."""

    name = "localize_global"
    params = {
        "mode": Param(
            str,
            "global",
            "global: particles over all free space, the robot moves; local: around initial_pose",
            choices=("global", "local"),
        ),
        "particles": Param(int, 2000, "particles while tracking (and in local mode)", min=50, max=200000),
        "particles_global": Param(int, 20000, "particles while the cloud is spread (global mode)", min=100, max=500000),
        "beams": Param(int, 60, "laser beams used per update (evenly spaced)", min=4, max=2000),
        "initial_pose": Param(
            (str, dict), "home", "local mode: a site location or {x, y, yaw}", refers="location", fields=POSE_FIELDS
        ),
        "initial_std_m": Param(float, 0.3, "local mode: std of the initial cloud", min=0.0, unit="m"),
        "initial_std_yaw_rad": Param(float, 0.3, "local mode: yaw std of the initial cloud", min=0.0, unit="rad"),
        "alpha_trans": Param(float, 0.05, "motion noise: translation std per metre", min=0.0),
        "alpha_rot": Param(float, 0.05, "motion noise: rotation std per radian", min=0.0),
        "conv_xy_m": Param(float, 0.05, "converged when the position std is below this", min=0.001, unit="m"),
        "conv_yaw_rad": Param(float, 0.05, "... and the yaw std below this", min=0.001, unit="rad"),
        "timeout_s": Param(float, 60.0, "give up after this much time", min=0.1, unit="s"),
        "min_scan_fit": Param(
            float,
            0.8,
            "converged only if this fraction of the beams ends within 10 cm of the map at the estimate",
            min=0.0,
            max=1.0,
        ),
        "lost_scan_fit": Param(
            float, 0.5, "tracking: lost after 5 scans in a row with fewer beams fitting than this", min=0.0, max=1.0
        ),
        "explore": Param(bool, True, "global mode: turn and wander while localizing"),
        "speed_m_s": Param(float, 0.25, "wander speed", min=0.0, max=1.0, unit="m/s"),
        "yaw_rate_rad_s": Param(float, 0.6, "turn rate while exploring", min=0.05, max=3.0, unit="rad/s"),
        "track": Param(bool, True, "after convergence, keep estimating every tick (pose_estimator service)"),
        "seed": Param(int, 0, "random seed of the filter", min=0, max=2**32 - 1),
    }
    reads = {
        "map_obstacles": Port(
            None, "K x 2 world points of obstacles the map lacks (follow_path): beams ending on them fit", optional=True
        ),
    }
    writes = {
        "robot_pose_est": Port(Pose2D, "estimated base pose in the world frame", kind="pose_estimate"),
        "robot_pose_cov": Port(np.ndarray, "3x3 covariance of (x, y, yaw)"),
        "particles": Port(np.ndarray, "N x 3 particles (x, y, yaw)", kind="particles"),
        "localized": Port(bool, "the estimate has converged (and is not lost)", kind="localized"),
    }
    failures = {
        "timeout": "not converged within `timeout_s`",
        "unknown_pose": "local mode: `initial_pose` is not a site location or a pose",
    }

    @classmethod
    def preload(cls) -> None:
        # numba, and every kernel's code loaded from its cache, before the first tick
        importlib.import_module(".lib.mcl", __package__).warm_up()

    def on_start(self) -> None:
        from .lib import mcl

        site = self.world.site()
        cfg = mcl.MCLConfig(
            particles=self.p.particles,
            alpha_trans=self.p.alpha_trans,
            alpha_rot=self.p.alpha_rot,
            conv_xy_m=self.p.conv_xy_m,
            conv_yaw_rad=self.p.conv_yaw_rad,
            particles_spread=self.p.particles_global if self.p.mode == "global" else 0,
        )
        pf = mcl.ParticleFilter(site.map, cfg, seed=self.p.seed)
        self.start_error = None
        if self.p.mode == "global":
            pf.init_global(self.p.particles_global)
        else:
            pose = resolve_pose(site, self.p.initial_pose)
            if pose is None:
                self.start_error = f"initial_pose {self.p.initial_pose!r} is not a site location or {{x, y, yaw}}"
                pose = Pose2D(0.0, 0.0, 0.0)
            pf.init_local(pose, self.p.initial_std_m, self.p.initial_std_yaw_rad)
        self.est = PoseEstimator(self.world, pf, self.p.beams, lost_fit=self.p.lost_scan_fit)
        self.est.known = lambda: self.bb_get("map_obstacles")
        self.t0 = self.world.time_s()
        self.turned = 0.0
        self.last_yaw = self.world.odometry().pose.yaw
        self._lost = False
        self.bb_set("localized", False)
        self.stop_service("pose_estimator")

    def _publish(self, localized: bool) -> None:
        _, cov = self.est.pf.estimate()  # cached: the same object until the next scan
        self.bb_set("robot_pose_est", self.est.pose())
        self.bb_set("robot_pose_cov", cov)
        self.bb_set("particles", self.est.pf.particles)
        self.bb_set("localized", localized)

    def _explore(self) -> None:
        yaw = self.world.odometry().pose.yaw
        self.turned += abs(math.remainder(yaw - self.last_yaw, 2 * math.pi))
        self.last_yaw = yaw
        if self.turned < 2 * math.pi:
            self.world.set_base_twist(BodyTwist(0.0, 0.0, self.p.yaw_rate_rad_s))
            return
        scan = self.est.last_scan or self.world.laser_scan()
        length_m, width_m = self.world.robot().footprint_xy_m
        self.world.set_base_twist(
            wander_twist(
                scan.ranges_m,
                scan.angles_rad,
                scan.T_base_laser,
                self.p.speed_m_s,
                self.p.yaw_rate_rad_s,
                front_m=0.5 * length_m,
                half_width_m=0.5 * width_m,
            )
        )

    def on_tick(self) -> Status:
        if self.start_error:
            return self.fail("unknown_pose", self.start_error)
        self.est.step()
        converged = self.est.pf.converged()
        if converged and self.est.fit < self.p.min_scan_fit:
            # a tight cloud the scan does not fit: a wrong mode (a room that
            # looks like another); start over rather than report it
            converged = False
            if self.p.mode == "global" and self.est.bad_fits >= self.est.lost_scans:
                self.log(f"converged to a pose the scan does not fit ({self.est.fit:.2f}): re-initializing", "WARN")
                self.est.pf.init_global(self.p.particles_global)
                self.est.bad_fits = 0
        self._publish(converged)
        sxy, syaw = self.est.pf.spread()
        self.feedback_message = (
            f"spread {sxy:.3f} m / {math.degrees(syaw):.1f} deg, {len(self.est.pf.particles)} particles"
        )
        if converged:
            self.world.set_base_twist(BodyTwist())
            pose = self.est.pose()
            self.log(
                f"localized at ({pose.x:.3f}, {pose.y:.3f}, {math.degrees(pose.yaw):.1f} deg) after {self.world.time_s() - self.t0:.1f} s"
            )
            if self.p.track:
                self.start_service("pose_estimator", self._track)
            return Status.SUCCESS
        if self.world.time_s() - self.t0 > self.p.timeout_s:
            self.world.set_base_twist(BodyTwist())
            return self.fail("timeout", f"not converged after {self.p.timeout_s:.0f} s ({self.feedback_message})")
        if self.p.mode == "global" and self.p.explore:
            self._explore()
        return Status.RUNNING

    def _track(self) -> None:
        """The pose_estimator service, every tick: the filter on a new scan,
        the odometry-propagated pose always; ``localized`` False when lost."""
        was_lost = self._lost
        if self.est.step():
            self._lost = self.est.lost()
            if self._lost and not was_lost:
                self.log(
                    f"pose estimate lost (scan fit {self.est.fit:.2f}, cluster weight "
                    f"{self.est.pf.cluster_weight():.2f})",
                    "WARN",
                )
        self._publish(not self._lost)

    def on_stop(self, new_status: Status) -> None:
        if new_status != Status.SUCCESS:
            self.world.set_base_twist(BodyTwist())
