"""A scripted delivery run by the real runner: the mission the log tests
and the log benchmarks record.

The tree has a delivery's shape: localize, then for each parcel go to its
table, align and pick under a retry (the first parcel's first align fails,
so the retry shows), go to the drop-off, place. Its skills are scripted
stand-ins registered under the shipped skills' names: each runs for its
``ticks`` parameter, then returns the next of its ``results``, writing what
the real skill writes (particles and a pose estimate while localizing, a
route, the estimate along it, obstacles the map lacks, ...). The world is a
stub (:class:`DeliveryWorld`) that puts the base where the scripted
follow_path drives it and senses a 240-beam scan at 10 Hz, joint states,
link and parcel poses and, while aligning, camera frames. The runner makes
the tick records, preemption and outcome as in every run, all from one
seed; no simulator, so a one-hour log takes about a minute.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from reparto.framework.mission import Mission, parse_mission
from reparto.framework.observer import TickObserver
from reparto.framework.registry import Registry
from reparto.framework.runner import Outcome, Runner
from reparto.framework.scene import Box, Parcel, Scene, SceneEvent, Table
from reparto.framework.sim.youbot import urdf_path
from reparto.framework.skill import Param, Port, Skill, Status
from reparto.framework.ticks import NodeInfo, Telemetry, TickRecord
from reparto.framework.validate import check_mission
from reparto.framework.world import (
    BodyTwist,
    CameraFrame,
    JointStates,
    LaserScan,
    OccupancyMap,
    Odometry,
    Pose2D,
    SiteInfo,
    TableInfo,
)

BENCH = Path(__file__).resolve().parent
"""This folder: scripts run in a child process put it on ``sys.path``."""
ROBOT_URDF = urdf_path()
"""The youBot's URDF, drawn on /robot/model (the stub's links are named as its links)."""
ARM_LINKS = (
    "arm_base",
    "arm_link_1",
    "arm_link_2",
    "arm_link_3",
    "arm_link_4",
    "arm_link_5",
    "gripper_tcp",
    "gripper_finger_left_link",
    "gripper_finger_right_link",
)
TICK_HZ = 20.0
HOME = Pose2D(1.0, 1.0, 0.0)


# ---------------------------------------------------------------- the world stub


class DeliveryWorld:
    """World and backend in one: the base is where it is told to be
    (:meth:`drive_to`), the arm where it is commanded, odometry exact (its
    frame is the world's). ``explode_after_tick``: stepping after that tick
    raises, as a simulator that fails."""

    def __init__(self, seed: int = 0, explode_after_tick: int | None = None):
        self.rng = np.random.default_rng(seed)
        self._site = delivery_site(seed)
        self.world = self
        self.t = 0.0
        self.n = 0
        self.pose = HOME
        self.joints = np.zeros(5)
        self.new_frames: list[CameraFrame] = []
        self.explode_after_tick = explode_after_tick

    # --- what the scripted skills use
    def time_s(self) -> float:
        return self.t

    def site(self) -> SiteInfo:
        return self._site

    def odometry(self) -> Odometry:
        return Odometry(self.t, self.pose, BodyTwist())

    def drive_to(self, pose: Pose2D) -> None:
        self.pose = pose

    def joint_states(self) -> JointStates:
        names = tuple(f"arm_joint_{i + 1}" for i in range(5))
        return JointStates(self.t, names, self.joints.copy(), np.zeros(5), 0.02)

    def set_arm_targets(self, q_rad) -> None:
        self.joints = np.asarray(q_rad, float)

    def capture_frame(self) -> CameraFrame:
        K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
        frame = CameraFrame(self.t, self.rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), K, np.eye(4))
        self.new_frames.append(frame)
        return frame

    # --- the backend
    def telemetry(self) -> Telemetry:
        scan = None
        if self.n % 2 == 0:  # the laser at 10 Hz when ticking at 20 Hz
            ranges = np.round(self.rng.uniform(0.3, 5.6, 240), 3)
            scan = LaserScan(self.t, -math.pi, 2 * math.pi / 240, 0.05, 5.6, ranges, Pose2D(0.25, 0.0, 0.0))
        T = self.pose.matrix()
        links = {}
        for i, name in enumerate(ARM_LINKS):
            L = T.copy()
            L[2, 3] = 0.1 + 0.05 * i + 0.01 * float(np.sum(self.joints[: min(i, 5)]))
            links[name] = L
        objects = {}
        for k in range(3):
            T_world_parcel = np.eye(4)
            T_world_parcel[:3, 3] = (2.0 + k, 3.0, 0.75)
            objects[f"parcel_{k}"] = T_world_parcel
        frames, self.new_frames = self.new_frames, []
        return Telemetry(
            t_s=self.t,
            scan=scan,
            joints=self.joint_states(),
            new_frames=frames,
            robot_pose_true=self.pose,
            object_poses_true=objects,
            link_poses_true=links,
        )

    def step(self, dt_s: float) -> None:
        if self.explode_after_tick is not None and self.n >= self.explode_after_tick:
            raise RuntimeError("simulator exploded")
        self.t = (self.n + 1) * dt_s
        self.n += 1

    def close(self) -> None:
        pass


# ------------------------------------------------------------ scripted skills


class _Scripted(Skill):
    """RUNNING for ``ticks`` ticks, then the next of ``results`` (the last
    repeating across the node's starts)."""

    failures = {"marker_not_found": "the scripted result was FAILURE"}
    params = {
        "ticks": Param(int, 1, "ticks before the result", min=1),
        "results": Param(list, ["SUCCESS"], "result of each start", items=Param(str)),
    }

    def setup_skill(self) -> None:
        self.attempt = 0

    def on_start(self) -> None:
        self.count = 0
        self.started()

    def on_tick(self) -> Status:
        self.count += 1
        self.feedback_message = f"{self.skill_name}: step {self.count}/{self.p.ticks}"
        self.ticked()
        if self.count < self.p.ticks:
            return Status.RUNNING
        result = self.p.results[min(self.attempt, len(self.p.results) - 1)]
        self.attempt += 1
        if result == "FAILURE":
            self.fail("marker_not_found")
            self.feedback_message = f"{self.skill_name}: marker not found"
            return Status.FAILURE
        return Status[result]

    def started(self) -> None:
        """The node starts (after ``count`` is reset)."""

    def ticked(self) -> None:
        """Each tick, before the result."""


class ScriptedLocalize(_Scripted):
    name = "localize_global"
    writes = {
        "particles": Port(np.ndarray, "N x 3 (x, y, yaw)", kind="particles"),
        "robot_pose_est": Port(Pose2D, "the cloud's mean", kind="pose_estimate"),
        "localized": Port(bool, "converged", kind="localized"),
    }

    def ticked(self) -> None:
        here = self.world.odometry().pose
        n = self.count
        p = self.rng.normal([here.x, here.y, 0.0], [2.0 / n, 2.0 / n, 0.5 / n], size=(1000, 3))
        self.bb_set("particles", p)
        self.bb_set("robot_pose_est", Pose2D(*(float(v) for v in p.mean(axis=0))))
        self.bb_set("localized", self.count >= self.p.ticks)


class ScriptedPlan(_Scripted):
    name = "plan_route"
    writes = {"route": Port(list, "30 poses on a straight line to a random goal", kind="route")}

    def started(self) -> None:
        here = self.world.odometry().pose
        goal = Pose2D(float(self.rng.uniform(1, 9)), float(self.rng.uniform(1, 7)), float(self.rng.uniform(-3, 3)))
        xs, ys = np.linspace(here.x, goal.x, 30), np.linspace(here.y, goal.y, 30)
        self.bb_set("route", [Pose2D(float(x), float(y), 0.0) for x, y in zip(xs, ys, strict=True)])
        self.log(f"route of 30 poses to ({goal.x:.2f}, {goal.y:.2f})")


class ScriptedFollow(_Scripted):
    name = "follow_path"
    reads = {
        "route": Port(list, "from plan_route", kind="route"),
        "map_obstacles": Port(None, "known", optional=True, kind="recorded_obstacles"),
    }
    writes = {
        "robot_pose_est": Port(Pose2D, "the pose driven to, with noise", kind="pose_estimate"),
        "path_progress": Port(float, "fraction of the route driven"),
        "map_obstacles": Port(None, "K x 2 world points seen halfway", kind="recorded_obstacles"),
    }

    def ticked(self) -> None:
        route = self.bb_get("route")
        start, goal = route[0], route[-1]
        f = min(1.0, self.count / self.p.ticks)
        pose = Pose2D(
            start.x + f * (goal.x - start.x),
            start.y + f * (goal.y - start.y),
            math.atan2(goal.y - start.y, goal.x - start.x),
        )
        self.world.drive_to(pose)
        noise = self.rng.normal(0, [0.03, 0.03, 0.01])
        self.bb_set("robot_pose_est", Pose2D(pose.x + noise[0], pose.y + noise[1], pose.yaw + noise[2]))
        self.bb_set("path_progress", round(f, 4))
        if self.count == self.p.ticks // 2:  # an obstacle the map lacks, seen on the way
            known = self.bb_get("map_obstacles")
            seen = self.rng.uniform([1, 1], [9, 7], (8, 2))
            self.bb_set("map_obstacles", seen if known is None else np.vstack([known, seen]))


class ScriptedAlign(_Scripted):
    name = "align_with_aruco"
    params = {**_Scripted.params, "frames": Param(bool, False, "capture a camera frame every 5 ticks")}
    writes = {"marker_offset": Port(list, "x, y, yaw error")}

    def ticked(self) -> None:
        self.bb_set("marker_offset", [float(v) for v in self.rng.normal(0, 0.01, 3)])
        if self.p.frames and self.count % 5 == 0:
            self.world.capture_frame()


class _ScriptedArm(_Scripted):
    writes = {"gripper_closed": Port(bool, "fingers closed on the parcel")}

    def ticked(self) -> None:
        self.world.set_arm_targets(self.world.joint_states().positions + self.rng.normal(0, 0.02, 5))
        self.bb_set("gripper_closed", self.name.startswith("pick") and self.count > self.p.ticks // 2)


class ScriptedPick(_ScriptedArm):
    name = "pick"


class ScriptedPlace(_ScriptedArm):
    name = "place"


SKILLS = (ScriptedLocalize, ScriptedPlan, ScriptedFollow, ScriptedAlign, ScriptedPick, ScriptedPlace)


def registry() -> Registry:
    """The scripted skills, under the shipped skills' names."""
    reg = Registry()
    for cls in SKILLS:
        reg.register(cls)
    return reg


# ------------------------------------------------------------------ the mission


def mission_text(parcels: int = 3, drive_ticks: int = 200, frames: bool = False, fail_last_place: bool = False) -> str:
    """The delivery mission's YAML; ``drive_ticks`` scales the driving legs."""

    def leg(skill: str, name: str, ticks: int, results=None, **extra) -> dict:
        fields: dict[str, Any] = {"name": name, "ticks": ticks, **extra}
        if results:
            fields["results"] = results
        return {skill: fields}

    def seq(name: str, children: list) -> dict:
        return {"sequence": {"name": name, "children": children}}

    children = [leg("localize_global", "localize_global", 60)]
    for k in range(parcels):
        align = leg("align_with_aruco", f"align_{k}", 30, ["FAILURE", "SUCCESS"] if k == 0 else None, frames=frames)
        retry = {
            "retry": {
                "name": f"retry_{k}",
                "attempts": 3,
                "child": seq(f"align_and_pick_{k}", [align, leg("pick", f"pick_{k}", 40)]),
            }
        }
        place = leg("place", f"place_{k}", 40, ["FAILURE"] if fail_last_place and k == parcels - 1 else None)
        go = [leg("plan_route", f"plan_route_{k}a", 1), leg("follow_path", f"follow_path_{k}a", drive_ticks)]
        back = [leg("plan_route", f"plan_route_{k}b", 1), leg("follow_path", f"follow_path_{k}b", drive_ticks)]
        children.append(
            seq(f"deliver_{k}", [seq(f"go_to_table_{k}", go), retry, seq(f"go_to_dropoff_{k}", back), place])
        )
    doc = {
        "mission": "synthetic_delivery",
        "blackboard": {"parcel": 7, "dropoff": "table_C"},
        "run": {"tick_hz": TICK_HZ, "time_limit_s": 86400},
        "tree": seq("mission", children),
    }
    return yaml.safe_dump(doc, sort_keys=False)


def delivery_mission(**shape) -> Mission:
    text = mission_text(**shape)
    mission = parse_mission(text, "synthetic_delivery.yaml")
    errors = check_mission(mission, registry(), check_scene=False)
    assert not errors, errors
    return mission


def run_delivery(
    observers: Sequence[TickObserver],
    seed: int = 1,
    *,
    max_ticks: int | None = None,
    handle_signals: bool = False,
    explode_after_tick: int | None = None,
    **shape,
) -> Outcome:
    """Run the delivery with the real runner on the stub, watched by
    ``observers``; ``max_ticks`` ends it (TIMEOUT) after that many ticks."""
    runner = Runner(
        delivery_mission(**shape),
        registry(),
        DeliveryWorld(seed, explode_after_tick),
        seed=seed,
        time_limit_s=(max_ticks - 1) / TICK_HZ if max_ticks else None,
        observers=observers,
    )
    return runner.run(handle_signals=handle_signals)


@dataclasses.dataclass
class Step:
    """What the runner handed its observers at one tick (the blackboard as it was then)."""

    record: TickRecord
    telemetry: Telemetry
    blackboard: dict


class Kept(TickObserver):
    """Keeps what the observers saw: the tree, and each tick's record as
    the log keeps it (``logged``) or whole (``steps``, blackboard copied)."""

    def __init__(self, steps: bool = False, logged: bool = True):
        self.keep_steps, self.keep_logged = steps, logged
        self.needs_telemetry = steps
        self.nodes: list[NodeInfo] = []
        self.records: list[TickRecord] = []
        self.steps: list[Step] = []

    def on_structure(self, nodes, t_s) -> None:
        self.nodes = list(nodes)

    def on_tick(self, record, telemetry, blackboard) -> None:
        if self.keep_logged:
            from reparto.framework.log.values import as_logged

            self.records.append(dataclasses.replace(record, blackboard=as_logged(record.blackboard)))
        if self.keep_steps:
            self.steps.append(Step(record, telemetry, dict(blackboard.items())))


def delivery_steps(seed: int = 1, max_ticks: int | None = None, **shape) -> tuple[list[NodeInfo], list[Step]]:
    """The tree and every tick's :class:`Step` of one run, for tests that
    feed an observer tick by tick."""
    kept = Kept(steps=True, logged=False)
    run_delivery([kept], seed, max_ticks=max_ticks, **shape)
    return kept.nodes, kept.steps


def run_metadata(seed: int, **shape) -> dict[str, Any]:
    return {"mission": mission_text(**shape), "seed": seed, "scene": "synthetic"}


def record_delivery(
    path, seed: int = 1, *, threaded: bool = True, process: bool = False, max_ticks: int | None = None, **shape
) -> tuple[list[NodeInfo], list[TickRecord]]:
    """Record the delivery into ``path`` (through a ProcessRecorder if
    ``process``, else an McapRecorder, ``threaded`` or not); returns the
    tree and the tick records as the log keeps them."""
    from reparto.framework.log import McapRecorder, ProcessRecorder

    world = {"scene": delivery_scene(seed), "robot_urdf": ROBOT_URDF}
    meta = run_metadata(seed, **shape)
    recorder = (
        ProcessRecorder(path, meta, delivery_site(seed), **world)
        if process
        else McapRecorder(path, meta, delivery_site(seed), threaded=threaded, **world)
    )
    kept = Kept()
    run_delivery([recorder, kept], seed, max_ticks=max_ticks, **shape)
    return kept.nodes, kept.records


# ---------------------------------------------------------------- the site


def delivery_scene(seed: int = 0) -> Scene:
    """The 3D scene of :func:`delivery_site`: four walls, the two tables,
    parcels 0-2 (the stub's ``parcel_<k>`` frames), an obstacle that
    appears at 5 s and a kidnap at 8 s."""
    walls = [
        Box("wall_s", (5.0, 0.0), (10.0, 0.1, 1.0)),
        Box("wall_n", (5.0, 8.0), (10.0, 0.1, 1.0)),
        Box("wall_w", (0.0, 4.0), (0.1, 8.0, 1.0)),
        Box("wall_e", (10.0, 4.0), (0.1, 8.0, 1.0)),
    ]
    tables = {
        n: Table(n, (x, 2.6), (0.6, 0.4), 0.4, "south", Pose2D(x, 2.0, math.pi / 2), (x, 2.6), (0.6, 0.4))
        for n, x in (("table_A", 2.0), ("table_C", 8.0))
    }
    parcels = {k: Parcel(k, "table_A", (2.0 + k, 3.0, 0.75), 0.0, 0.05, 0.1) for k in range(3)}
    events = [
        SceneEvent(5.0, "add_obstacle", obstacle=Box("event_obstacle_0", (5.0, 5.0), (0.3, 0.3, 0.5))),
        SceneEvent(8.0, "kidnap", pose=Pose2D(4.0, 4.0, 1.0)),
    ]
    return Scene(
        name="synthetic",
        path=Path("synthetic.yaml"),
        description="synthetic room",
        floor_size_xy_m=(10.0, 8.0),
        wall_height_m=1.0,
        walls=walls,
        furniture=[Box("cabinet", (9.0, 7.0), (0.8, 0.4, 1.2))],
        obstacles=[Box("box_0", (6.0, 6.0), (0.4, 0.4, 0.4))],
        tables=tables,
        parcels=parcels,
        locations={"home": HOME},
        events=events,
        map_path=Path("synthetic.png"),
        marker_length_m=0.04,
        parcel_size_m=0.05,
    )


def delivery_site(seed: int = 0) -> SiteInfo:
    """A 10 m x 8 m walled room at 5 cm with a few boxes and two tables."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((160, 200), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for _ in range(5):
        r, c = rng.integers(20, 140), rng.integers(20, 180)
        occ[r : r + 10, c : c + 15] = True
    tables = {
        n: TableInfo(n, Pose2D(x, 2.0, math.pi / 2), 0.4, (x, 2.6), (0.6, 0.4))
        for n, x in (("table_A", 2.0), ("table_C", 8.0))
    }
    return SiteInfo(
        map=OccupancyMap(occ, 0.05, Pose2D(0.0, 0.0, 0.0)),
        locations={"home": HOME},
        tables=tables,
        marker_length_m=0.04,
    )


if __name__ == "__main__":  # python bench/_scripted_delivery.py OUT.mcap: record the default delivery
    nodes, records = record_delivery(sys.argv[1], frames=True)
    print(f"{len(records)} ticks, {len(nodes)} nodes -> {os.fspath(sys.argv[1])}")
