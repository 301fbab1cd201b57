"""The skill's side of the simulated youBot: readings in, commands out.

:class:`RobotPort` is all that the :class:`~reparto.framework.world.World`
a skill receives refers to. It holds the latest sensor readings (published
by :class:`~.backend.SimBackend` after every step), the commands the skill
gave since (applied by the backend at the start of the next step: the
physics does not move in between, so nothing changes by the delay), the
site's prior knowledge and the robot's datasheet. It holds no simulator
object, so no chain of attributes from a skill reaches the true poses.

The wrist camera must render on demand, which needs the scene. The render
runs on a thread of its own (:class:`RenderThread`, owned by the backend);
the port only holds the two queues it talks through (:class:`CameraLink`).
"""

from __future__ import annotations

import math
import queue
import threading
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np

from ..narrow_world import NarrowWorld, narrow
from ..world import BodyTwist, CameraFrame, JointStates, LaserScan, Odometry, RobotInfo, SiteInfo
from . import youbot as yb
from .mecanum import wheel_speeds_from_twist

MAX_WHEEL_RAD_S = 0.8 / yb.MECANUM.wheel_radius_m
"""Wheel speed limit (rad/s): 0.8 m/s at the rim."""


def limit_wheel_speeds(w_rad_s: np.ndarray, max_rad_s: float = MAX_WHEEL_RAD_S) -> np.ndarray:
    """Scale four wheel speeds (rad/s) down together so that none exceeds
    ``max_rad_s`` (keeps the direction of motion); validates them."""
    w = np.asarray(w_rad_s, dtype=float)
    speeds = w.tolist() if w.shape == (4,) else None  # four floats: cheaper than numpy's reductions
    if speeds is None or not all(map(math.isfinite, speeds)):
        raise ValueError("wheel speeds must be 4 finite numbers (FL, FR, RL, RR) in rad/s")
    peak = max(map(abs, speeds))
    return w * (max_rad_s / peak) if peak > max_rad_s else w.copy()


def clip_arm_targets(q_rad: np.ndarray) -> np.ndarray:
    """The five arm joint targets (rad) clipped to the joint limits; validates them."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (5,) or not np.all(np.isfinite(q)):
        raise ValueError("arm targets must be 5 finite joint angles in rad")
    return np.clip(q, yb.ARM_LOWER_RAD, yb.ARM_UPPER_RAD)


def clip_gripper_width(width_m: float) -> float:
    """The finger opening (m) clipped to [0, max width]; validates it."""
    width_m = float(width_m)
    if not math.isfinite(width_m):
        raise ValueError("gripper width must be finite")
    return min(max(width_m, 0.0), yb.GRIPPER_MAX_WIDTH_M)


class CameraLink:
    """The caller's end of a :class:`RenderThread`: ``capture()`` asks for
    one frame and waits for it. Holds queues and an event, nothing else."""

    __slots__ = ("_requests", "_replies", "_alive")

    def __init__(self, requests: queue.SimpleQueue, replies: queue.SimpleQueue, alive: threading.Event):
        self._requests, self._replies, self._alive = requests, replies, alive

    def capture(self) -> CameraFrame:
        if not self._alive.is_set():
            raise RuntimeError("the wrist camera is closed")
        self._requests.put(True)
        while True:
            try:
                ok, value = self._replies.get(timeout=0.5)
                break
            except queue.Empty:
                if not self._alive.is_set():
                    raise RuntimeError("the wrist camera closed while rendering") from None
        if not ok:
            raise RuntimeError(value)
        return value


class RenderThread:
    """Runs ``render()`` (a method of ``owner``) on a daemon thread, one call
    per request of its :class:`CameraLink`. It holds ``owner`` weakly and
    ends when ``owner`` is gone or :meth:`stop` is called. Errors reach the
    caller as text only (a traceback's frames would lead back to the scene)."""

    def __init__(self, owner: Any, render: Callable[[Any], CameraFrame]):
        self._requests: queue.SimpleQueue = queue.SimpleQueue()
        self._replies: queue.SimpleQueue = queue.SimpleQueue()
        self._alive = threading.Event()
        self._alive.set()
        self.link = CameraLink(self._requests, self._replies, self._alive)
        self._thread = threading.Thread(
            target=_serve,
            args=(weakref.ref(owner), render, self._requests, self._replies, self._alive),
            name="reparto-wrist-camera",
            daemon=True,
        )
        self._thread.start()

    def stop(self) -> None:
        self._alive.clear()
        self._requests.put(False)
        self._thread.join(timeout=5.0)


def _serve(owner_ref, render, requests: queue.SimpleQueue, replies: queue.SimpleQueue, alive: threading.Event) -> None:
    try:
        while alive.is_set():
            try:
                request = requests.get(timeout=1.0)
            except queue.Empty:
                if owner_ref() is None:
                    return
                continue
            owner = owner_ref()
            if not request or owner is None:
                return
            try:
                replies.put((True, render(owner)))
            except Exception as exc:  # noqa: BLE001 - reported to the skill that asked
                replies.put((False, f"wrist camera: {type(exc).__name__}: {exc}"))
            del owner
    finally:
        alive.clear()


class RobotPort:
    """Readings and commands shared by the backend and the skills' world.

    The backend writes ``now_s``, ``last_odometry``, ``last_scan`` and
    ``last_joints`` after each step and takes the commands with
    :meth:`take_commands`."""

    __slots__ = (
        "now_s",
        "last_odometry",
        "last_scan",
        "last_joints",
        "_site",
        "_robot",
        "_camera",
        "_wheel_cmd",
        "_arm_cmd",
        "_gripper_cmd",
    )

    def __init__(self, site: SiteInfo, robot: RobotInfo, camera: CameraLink):
        self._site, self._robot, self._camera = site, robot, camera
        self.now_s = 0.0
        self.last_odometry: Odometry | None = None
        self.last_scan: LaserScan | None = None
        self.last_joints: JointStates | None = None
        self._wheel_cmd: np.ndarray | None = None
        self._arm_cmd: np.ndarray | None = None
        self._gripper_cmd: float | None = None

    def take_commands(self) -> tuple[np.ndarray | None, np.ndarray | None, float | None]:
        """``(wheel_rad_s, arm_q_rad, gripper_width_m)`` given since the
        last call, each None when not given; clears them."""
        out = (self._wheel_cmd, self._arm_cmd, self._gripper_cmd)
        self._wheel_cmd = self._arm_cmd = self._gripper_cmd = None
        return out

    # --- the World interface (see reparto.framework.world.World)
    def time_s(self) -> float:
        return self.now_s

    def site(self) -> SiteInfo:
        return self._site

    def robot(self) -> RobotInfo:
        return self._robot

    def set_wheel_speeds(self, wheel_rad_s: np.ndarray) -> None:
        self._wheel_cmd = limit_wheel_speeds(wheel_rad_s)

    def set_base_twist(self, twist: BodyTwist) -> None:
        self._wheel_cmd = limit_wheel_speeds(wheel_speeds_from_twist(twist, yb.MECANUM))

    def odometry(self) -> Odometry:
        return self.last_odometry  # type: ignore[return-value]

    def laser_scan(self) -> LaserScan:
        return self.last_scan  # type: ignore[return-value]

    def set_arm_targets(self, q_rad: np.ndarray) -> None:
        self._arm_cmd = clip_arm_targets(q_rad)

    def set_gripper_width(self, width_m: float) -> None:
        self._gripper_cmd = clip_gripper_width(width_m)

    def joint_states(self) -> JointStates:
        return self.last_joints  # type: ignore[return-value]

    def capture_frame(self) -> CameraFrame:
        return self._camera.capture()

    def world(self) -> NarrowWorld:
        """The World a skill gets: this port's interface methods."""
        return narrow(self)
