"""The SAPIEN youBot backend: one simulated robot in one scene.

:class:`SimBackend` owns the SAPIEN scene and advances it; it hands out
``world`` (the skill-facing :class:`~reparto.framework.world.World`, a
:class:`~reparto.framework.narrow_world.NarrowWorld` over a
:class:`~.port.RobotPort` that holds readings and commands only, never the
simulator) and :class:`SimTruth` (the evaluation-only
:class:`~reparto.framework.world.GroundTruth`).

Timing: :meth:`SimBackend.step` runs ``round(dt * physics_hz)`` PhysX
substeps (default 200 Hz), fires due scene events between substeps, updates
the wheel odometry once per call and the laser at its own rate (default
10 Hz). Commands a skill gives take effect at the start of the next step.
The camera renders only when a skill calls ``capture_frame`` (on the
backend's render thread, see :mod:`.port`).
"""

from __future__ import annotations

import math
import time

import numpy as np
import sapien

from ..errors import Diagnostic, InputError
from ..scene import Scene, SceneEvent
from ..ticks import LazyPoses, Telemetry
from ..world import CameraFrame, JointStates, Pose2D, SiteInfo, wrap_angle
from . import youbot as yb
from .build import add_box, add_parcel, build_static
from .laser import Laser, LaserConfig
from .mecanum import twist_from_wheel_speeds, wheel_angles_after
from .odometry import OdometryNoise, WheelOdometry
from .options import DriveGains, substeps_per_tick
from .port import RenderThread, RobotPort, clip_arm_targets, clip_gripper_width, limit_wheel_speeds

ROBOT_GROUP_BIT = 1 << 5
"""Collision-group bit (word 2) shared by all robot shapes: no self-collision."""

_MEASURED_JOINTS = yb.ARM_JOINTS + yb.FINGER_JOINTS
"""The joints of the robot's joint states, in their order."""


class _Robot:
    """The loaded articulation with name -> index lookups."""

    def __init__(self, scene: sapien.Scene, gains: DriveGains):
        loader = scene.create_urdf_loader()
        loader.fix_root_link = True
        finger_mat = scene.create_physical_material(1.2, 1.2, 0.0)
        self.art = loader.load(str(yb.urdf_path()))
        self.art.set_name("youbot")
        self.joints = {j.name: j for j in self.art.get_active_joints()}
        names = [j.name for j in self.art.get_active_joints()]
        self.index = {n: i for i, n in enumerate(names)}
        self.links = {link.name: link for link in self.art.get_links()}
        self.base_idx = [self.index[n] for n in yb.BASE_JOINTS]
        self.wheel_idx = [self.index[n] for n in yb.WHEEL_JOINTS]
        self.arm_idx = [self.index[n] for n in yb.ARM_JOINTS]
        self.finger_idx = [self.index[n] for n in yb.FINGER_JOINTS]
        g = gains
        for j in self.art.get_active_joints():
            j.set_friction(0.0)
        for n in yb.BASE_JOINTS[:2]:
            self.joints[n].set_drive_properties(0.0, g.base_damping, g.base_force_limit)
        self.joints["base_yaw"].set_drive_properties(0.0, g.yaw_damping, g.yaw_force_limit)
        for n in yb.WHEEL_JOINTS:
            self.joints[n].set_drive_properties(0.0, 50.0, 100.0)
        for n in yb.ARM_JOINTS:
            self.joints[n].set_drive_properties(g.arm_stiffness, g.arm_damping, g.arm_force_limit)
        for n in yb.FINGER_JOINTS:
            self.joints[n].set_drive_properties(g.finger_stiffness, g.finger_damping, g.finger_force_limit)
        for link in self.art.get_links():
            link.linear_damping, link.angular_damping = 0.0, 0.0
            if link.name.startswith(("arm_", "gripper_", "wrist_")):
                link.disable_gravity = True  # the arm controller's gravity compensation
            for shape in link.get_collision_shapes():
                gr = list(shape.get_collision_groups())
                gr[2] |= ROBOT_GROUP_BIT
                shape.set_collision_groups(gr)
                if link.name.startswith("gripper_finger"):
                    shape.set_physical_material(finger_mat)
        self.art.set_solver_position_iterations(12)
        self.art.set_solver_velocity_iterations(2)
        self.base_link = self.links["base_link"]
        self.measured_idx = np.array(self.arm_idx + self.finger_idx)
        """qpos indices of the joint states' joints (arm, then fingers)."""
        self.truth_links = [(n, link) for n, link in self.links.items() if n.startswith(("arm_", "gripper_"))]
        """The links whose world poses the truth reports, in the URDF's order."""
        self.base_drives = tuple(self.joints[n].set_drive_velocity_target for n in yb.BASE_JOINTS)
        """The base's x, y and yaw velocity-target setters, called every substep."""
        self.wheel_drives = tuple(self.joints[n].set_drive_velocity_target for n in yb.WHEEL_JOINTS)
        """The wheels' velocity-target setters (FL, FR, RL, RR), called on a wheel command."""
        self.arm_drives = tuple(self.joints[n].set_drive_target for n in yb.ARM_JOINTS)
        self.finger_drives = tuple(self.joints[n].set_drive_target for n in yb.FINGER_JOINTS)
        """The arm's and the fingers' position-target setters, called on their commands."""

    def qpos(self) -> np.ndarray:
        return self.art.get_qpos()

    def base_pose(self, q: np.ndarray | None = None) -> Pose2D:
        q = self.qpos() if q is None else q
        x, y, yaw = (float(q[i]) for i in self.base_idx)
        return Pose2D(x, y, wrap_angle(yaw))

    def set_base_pose(self, pose: Pose2D) -> None:
        q, v = self.qpos(), self.art.get_qvel()
        for i, val in zip(self.base_idx, (pose.x, pose.y, pose.yaw)):
            q[i], v[i] = val, 0.0
        self.art.set_qpos(q)
        self.art.set_qvel(v)


class SimTruth:
    """Ground truth for the runner, logger, benchmarks and tests."""

    def __init__(self, backend: SimBackend):
        self._b = backend

    def robot_pose(self) -> Pose2D:
        """The base's true pose now (one object a step, shared by its readers)."""
        return self._b._base_pose_true()

    def object_poses(self) -> dict[str, np.ndarray]:
        return {name: e.get_pose().to_transformation_matrix() for name, e in self._b._parcels.items()}

    def in_collision(self) -> bool:
        base = self._b._robot.base_link
        for c in self._b._scene.physx_system.get_contacts():
            bodies = (c.bodies[0], c.bodies[1])
            if base in bodies:
                other = bodies[1] if bodies[0] is base else bodies[0]
                if other.entity is not None and other.entity.name == "ground":
                    continue
                if any(p.separation < 1e-3 for p in c.points):
                    return True
        return False

    def link_poses(self) -> dict[str, np.ndarray]:
        """World poses (4x4) of the arm and gripper links."""
        return {n: link.entity_pose.to_transformation_matrix() for n, link in self._b._robot.truth_links}


class SimBackend:
    """Drives the simulation; see the module docstring for timing."""

    @property
    def robot_urdf(self):
        """The robot's URDF, for whoever draws it (the log's /robot/model)."""
        return yb.urdf_path()

    def __init__(
        self,
        scene: Scene,
        seed: int,
        start="home",
        *,
        laser: LaserConfig = LaserConfig(),
        odometry_noise: OdometryNoise = OdometryNoise(),
        physics_hz: float = 200.0,
        camera_size: tuple[int, int] = yb.CAMERA_SIZE_PX,
        gains: DriveGains = DriveGains(),
    ):
        self.model = scene
        self.seed = int(seed)
        self.rng = np.random.default_rng(seed)
        self.physics_hz = float(physics_hz)
        self._t = 0.0
        self._substeps = 0
        sapien.physx.set_scene_config(enable_tgs=True, enable_pcm=True, bounce_threshold=2.0)
        sapien.physx.set_default_material(0.6, 0.6, 0.0)
        self._scene = sapien.Scene([sapien.physx.PhysxCpuSystem(), _render_system()])
        self._scene.set_timestep(1.0 / self.physics_hz)
        self._obstacles = build_static(self._scene, scene)
        self._parcels = {
            f"parcel_{p.id}": add_parcel(self._scene, p, scene.marker_length_m) for p in scene.parcels.values()
        }
        self._robot = _Robot(self._scene, gains)
        self._robot_info = yb.robot_info()
        self._site_cache: SiteInfo | None = None
        start_pose = self._resolve_start(start)
        q = np.zeros(self._robot.art.dof)
        q[self._robot.base_idx] = [start_pose.x, start_pose.y, start_pose.yaw]
        self._robot.art.set_qpos(q)
        self._q_end: np.ndarray | None = None
        """The joint positions the last step ended in (None while stepping):
        read once a step for the laser, the joint states and the truth."""
        self._pose_end: Pose2D | None = None
        """The base's true pose from ``_q_end``, made when first asked for."""
        self._wheel_cmd = np.zeros(4)
        self._wheel_angle = np.zeros(4)
        self._arm_cmd = np.zeros(5)
        self._finger_cmd = yb.GRIPPER_MAX_WIDTH_M / 2
        self._command_arm(np.zeros(5))
        self._command_gripper(yb.GRIPPER_MAX_WIDTH_M)
        self._odom = WheelOdometry(yb.MECANUM, odometry_noise, self.rng)
        self._odom.update(self._encoders(), 0.0)
        lx, ly, lz = yb.LASER_XYZ_M
        self._laser = Laser(self._scene.physx_system, laser, Pose2D(lx, ly, 0.0), lz, self.rng)
        self._scan = self._laser.scan(start_pose, 0.0)
        self._scan_period = 1.0 / laser.rate_hz
        self._next_scan_t = self._scan_period
        self._new_scan = True
        self._events: list[SceneEvent] = list(scene.events)
        self.fired_events: list[SceneEvent] = []
        self._camera = None
        self._camera_size = camera_size
        self._new_frames: list[CameraFrame] = []
        self.first_frame_s: float | None = None
        """Wall seconds the first rendered frame took (lavapipe compiles the
        render pipelines then, once per process); None until one is rendered."""
        self._render_thread = RenderThread(self, SimBackend._capture)
        self._port = RobotPort(self._site(), self._robot_info, self._render_thread.link)
        self._publish(self._settle())
        self.world = self._port.world()
        self.truth = SimTruth(self)

    # ------------------------------------------------------------ setup helpers
    def _resolve_start(self, start) -> Pose2D:
        if isinstance(start, Pose2D):
            return start
        if start == "random":
            return random_free_pose(self.model, self._site().map, self.rng)
        if isinstance(start, str) and start in self.model.locations:
            return self.model.locations[start]
        raise InputError(
            Diagnostic(
                str(self.model.path),
                1,
                1,
                f"unknown start {start!r}",
                "a location (" + ", ".join(sorted(self.model.locations)) + "), 'random' or a pose",
            )
        )

    def _site(self) -> SiteInfo:
        if self._site_cache is None:
            self._site_cache = self.model.site_info()
        return self._site_cache

    # ------------------------------------------------------------ commands
    def _take_commands(self) -> None:
        """Apply what the skills commanded through the port since the last step."""
        wheels, arm, gripper = self._port.take_commands()
        if wheels is not None:
            self._command_wheels(wheels)
        if arm is not None:
            self._command_arm(arm)
        if gripper is not None:
            self._command_gripper(gripper)

    def _publish(self, q: np.ndarray) -> None:
        """Hand the latest readings to the port (what the skills' world
        reads); ``q``: the joint positions :meth:`_settle` read."""
        port = self._port
        port.now_s = self._t
        port.last_odometry = self._odom.reading()
        port.last_scan = self._scan
        port.last_joints = self._joint_states(q)

    def _command_wheels(self, w: np.ndarray) -> None:
        self._wheel_cmd = limit_wheel_speeds(w)
        for set_target, v in zip(self._robot.wheel_drives, self._wheel_cmd.tolist()):
            set_target(v)

    def _command_arm(self, q: np.ndarray) -> None:
        self._arm_cmd = clip_arm_targets(q)
        for set_target, v in zip(self._robot.arm_drives, self._arm_cmd.tolist()):
            set_target(v)

    def _command_gripper(self, width_m: float) -> None:
        self._finger_cmd = clip_gripper_width(width_m) / 2
        for set_target in self._robot.finger_drives:
            set_target(self._finger_cmd)

    # ------------------------------------------------------------ sensing
    def _encoders(self) -> np.ndarray:
        """Unwrapped wheel angles (rad). The motors' velocity loops are taken
        as ideal: a wheel turns exactly as commanded, so when the chassis is
        blocked the wheels spin and odometry runs away, as on the real base."""
        return self._wheel_angle.copy()

    def _settle(self) -> np.ndarray:
        """Read (and return) the joint positions the world rests in until
        the next step: one SAPIEN copy a step, for the laser's pose, the
        joint states and the truth (the base's pose made from it on demand)."""
        q = self._q_end = self._robot.qpos()
        self._pose_end = None
        return q

    def _base_pose_true(self) -> Pose2D:
        """The base's true pose: from the last step's end positions, made
        once a step; read afresh while a step runs (nothing asks then)."""
        pose = self._pose_end
        if pose is None:
            q = self._q_end
            if q is None:
                return self._robot.base_pose()
            pose = self._pose_end = self._robot.base_pose(q)
        return pose

    def _joint_states(self, q: np.ndarray) -> JointStates:
        """The arm's and fingers' states from the positions ``q`` and the
        velocities now; the gripper's width is the two fingers' sum."""
        robot = self._robot
        v = robot.art.get_qvel()
        idx = robot.measured_idx
        fingers = q[robot.finger_idx]  # float32: summed in float32, as SAPIEN's values are
        return JointStates(self._t, _MEASURED_JOINTS, q[idx], v[idx], float(fingers.sum()))

    def _wrist_camera(self):
        """The wrist camera, created on first use. (SAPIEN's "minimal"
        shader would be ~5x cheaper per frame but renders black here.)"""
        if self._camera is None:
            w, h = self._camera_size
            mount = self._robot.links["wrist_camera_link"].entity
            self._camera = self._scene.add_mounted_camera(
                "wrist_camera", mount, sapien.Pose(), w, h, yb.CAMERA_FOVY_RAD, 0.01, 20.0
            )
        return self._camera

    def warm_up_renderer(self) -> float:
        """Render one throw-away wrist frame now; returns its cost in s.

        The first frame of a process compiles the render pipelines (lavapipe
        JIT-compiles them: seconds to tens of seconds on a loaded CPU).
        Benchmarks call this to keep that cost out of a mission's wall time;
        ``reparto run`` does not, so a mission's first tick does not wait for
        it and a mission without a camera never pays it. (A warm-up thread
        does not help: SAPIEN holds the GIL while it renders.) The frame
        changes nothing in the simulation."""
        t0 = time.perf_counter()
        camera = self._wrist_camera()
        self._scene.update_render()
        camera.take_picture()
        camera.get_picture("Color")
        cost = time.perf_counter() - t0
        if self.first_frame_s is None:
            self.first_frame_s = cost
        return cost

    def _capture(self) -> CameraFrame:
        t0 = time.perf_counter()
        camera = self._wrist_camera()  # before update_render: a new camera needs one
        self._scene.update_render()
        camera.take_picture()
        rgba = camera.get_picture("Color")
        if self.first_frame_s is None:
            self.first_frame_s = time.perf_counter() - t0
        rgb = (np.clip(rgba[..., :3], 0, 1) * 255 + 0.5).astype(np.uint8)
        q = self._robot.qpos()[self._robot.arm_idx]
        frame = CameraFrame(self._t, rgb, camera.get_intrinsic_matrix().astype(float), yb.T_armbase_camera(q))
        self._new_frames.append(frame)
        return frame

    # ------------------------------------------------------------ stepping

    def _fire(self, ev: SceneEvent) -> None:
        if ev.kind == "kidnap" and ev.pose is not None:
            self._robot.set_base_pose(ev.pose)
        elif ev.kind == "add_obstacle" and ev.obstacle is not None:
            self._obstacles[ev.obstacle.name] = add_box(self._scene, ev.obstacle)
        elif ev.kind == "remove_obstacle" and ev.name is not None:
            ent = self._obstacles.pop(ev.name, None)
            if ent is not None:
                self._scene.remove_entity(ent)
        self.fired_events.append(ev)

    def step(self, dt_s: float) -> None:
        """Advance ``dt_s`` seconds of sim time (whole physics substeps)."""
        n = substeps_per_tick(self.physics_hz, 1.0 / dt_s) if dt_s > 0 else None
        if n is None:
            raise ValueError(f"a step of {dt_s} s is not a whole number of {self.physics_hz:g} Hz physics substeps")
        self._take_commands()
        self._q_end = self._pose_end = None  # the world moves: read it afresh until the step's end
        yaw_idx = self._robot.base_idx[2]
        twist = twist_from_wheel_speeds(self._wheel_cmd, yb.MECANUM)  # the wheels' command holds for the step
        vx, vy, wz = twist.vx, twist.vy, twist.wz
        wheel_turn = self._wheel_cmd * (1.0 / self.physics_hz)  # rad per substep
        self._wheel_angle = wheel_angles_after(self._wheel_angle, wheel_turn, n)  # read only after the step
        # the substeps' loop, ~16000 times a delivery: bound methods, no lookups
        get_qpos, physx_step = self._robot.art.get_qpos, self._scene.physx_system.step
        set_vx, set_vy, set_wz = self._robot.base_drives
        events, hz = self._events, self.physics_hz
        substeps, t = self._substeps, self._t
        set_wz(wz)  # the yaw rate's target holds for the step (world and body z agree)
        for _ in range(n):
            while events and events[0].at_s <= t + 1e-9:
                self._fire(events.pop(0))
            # the commanded body twist as world-frame drive targets at the base's heading now
            yaw = float(get_qpos()[yaw_idx])
            c, s = math.cos(yaw), math.sin(yaw)
            set_vx(c * vx - s * vy)
            set_vy(s * vx + c * vy)
            physx_step()
            substeps += 1
            t = substeps / hz  # no drift from summing h
        self._substeps, self._t = substeps, t
        self._odom.update(self._encoders(), self._t)
        q = self._settle()
        if self._t + 1e-9 >= self._next_scan_t:
            self._scan = self._laser.scan(self._base_pose_true(), self._t)
            self._new_scan = True
            while self._next_scan_t <= self._t + 1e-9:
                self._next_scan_t += self._scan_period
        self._publish(q)

    def telemetry(self) -> Telemetry:
        """Sensor readings and truth for the logger; camera frames since the last call."""
        frames, self._new_frames = self._new_frames, []
        current = lambda n=self._substeps: self._substeps == n  # noqa: E731 - the poses are this step's
        return Telemetry(
            t_s=self._t,
            odometry=self._port.last_odometry,  # these three were read at the last step's end;
            scan=self._scan,
            joints=self._port.last_joints,  # nothing moved since
            new_frames=frames,
            robot_pose_true=self._base_pose_true(),
            object_poses_true=LazyPoses(self.truth.object_poses, current),  # read when looked at (the log: at tf_hz)
            link_poses_true=LazyPoses(self.truth.link_poses, current),
        )

    def close(self) -> None:
        self._render_thread.stop()
        self._scene = None


_KEEP_RENDER_CONTEXT: list = []
"""One bare render system held for the process's lifetime (see :func:`_render_system`)."""


def _render_system():
    """A render system for a new scene. The first call also makes one that
    the process keeps: SAPIEN frees its render context, and with it the
    pipelines lavapipe compiled (seconds to tens of seconds of CPU on a
    process's first frame), when the last render system is gone, so a
    process that builds world after world (a batch worker, a test session)
    would compile them again whenever the garbage collector happened to
    free the previous world first. Measured: a first frame after the last
    world was freed 17.5 s, with one bare render system held 0.25 s."""
    try:
        if not _KEEP_RENDER_CONTEXT:
            _KEEP_RENDER_CONTEXT.append(sapien.render.RenderSystem())
        return sapien.render.RenderSystem()
    except Exception as exc:  # no Vulkan device at all
        raise RuntimeError(
            "SAPIEN found no Vulkan device to render with "
            f"({exc}); install Mesa's lavapipe (mesa-vulkan-drivers, Mesa >= 23) for CPU rendering"
        ) from None


def random_free_pose(scene: Scene, occupancy, rng: np.random.Generator, clearance_m: float = 0.45) -> Pose2D:
    """A pose in the map's free space at least ``clearance_m`` from any known
    obstacle and clear of the scene's unknown obstacles, yaw uniform."""
    import cv2

    from ..maps import rasterize_boxes

    free = ~occupancy.occupied
    if occupancy.unknown is not None:
        free &= ~occupancy.unknown
    dist = cv2.distanceTransform(np.where(occupancy.occupied | ~free, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    ok = dist * occupancy.resolution_m >= clearance_m
    if scene.obstacles:
        unk = rasterize_boxes(
            scene.obstacles, occupancy.shape, occupancy.origin, occupancy.resolution_m, yb.LASER_XYZ_M[2]
        )
        d2 = cv2.distanceTransform(np.where(unk, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
        ok &= d2 * occupancy.resolution_m >= clearance_m
    rows, cols = np.nonzero(ok)
    if len(rows) == 0:
        raise InputError(Diagnostic(str(scene.path), 1, 1, "no free space for a random start"))
    k = int(rng.integers(len(rows)))
    x, y = occupancy.cell_to_world(rows[k], cols[k])
    return Pose2D(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
