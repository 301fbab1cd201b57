"""A synthetic delivery mission for testing and benchmarking the log.

A real py_trees tree (sequences, retries) of mocked skills that run for a
scripted number of ticks, shaped like a delivery run: localize, then for
each parcel go to its table, align (the first attempt of the first parcel
fails, so the retry shows), pick, go to the drop-off, place. It yields what
the runner would hand the recorder (TickRecord, Telemetry, blackboard),
with a 240-beam scan at 10 Hz, 1000 particles during localization, joint
states and link/object poses, all from one seed. No simulator involved.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import py_trees
from py_trees.common import Status

from ..sim.youbot import urdf_path
from ..scene import Box, Parcel, Scene, SceneEvent, Table
from ..ticks import LogMessage, NodeInfo, NodeTick, Telemetry, TickRecord
from ..world import CameraFrame, JointStates, LaserScan, OccupancyMap, Pose2D, SiteInfo, TableInfo

ROBOT_URDF = urdf_path()
"""The youBot's URDF, drawn on /robot/model (the synthetic links are named as its links)."""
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


_WRITTEN_KINDS = {
    "localize_global": {"robot_pose_est": "pose_estimate", "particles": "particles", "localized": "localized"},
    "plan_route": {"route": "route"},
    "follow_path": {"map_obstacles": "recorded_obstacles"},
}
"""The port kinds the mocked skills write, as the real ones declare them."""


class _Mock(py_trees.behaviour.Behaviour):
    """A skill stand-in: RUNNING for ``ticks`` ticks, then its scripted result."""

    def __init__(self, name: str, skill: str, ticks: int, results: list[Status], mission: SyntheticMission):
        super().__init__(name)
        self.skill, self.ticks, self.results, self.mission = skill, ticks, list(results), mission
        self.attempt = 0
        self.count = 0

    def initialise(self) -> None:
        self.count = 0
        self.mission.on_start(self)

    def update(self) -> Status:
        self.count += 1
        self.feedback_message = f"{self.skill}: step {self.count}/{self.ticks}"
        self.mission.on_tick(self)
        if self.count < self.ticks:
            return Status.RUNNING
        result = self.results[min(self.attempt, len(self.results) - 1)]
        self.attempt += 1
        if result == Status.FAILURE:
            self.feedback_message = f"{self.skill}: marker not found"
        return result


@dataclass
class SyntheticStep:
    record: TickRecord
    telemetry: Telemetry
    blackboard: dict


class SyntheticMission:
    """Deterministic mission of ``parcels`` deliveries ticked at ``tick_hz``;
    ``drive_ticks`` scales the driving legs (longer legs, longer log)."""

    def __init__(
        self,
        seed: int = 0,
        parcels: int = 3,
        tick_hz: float = 20.0,
        drive_ticks: int = 200,
        particles: int = 1000,
        frames: bool = False,
        fail_last_place: bool = False,
    ):
        self.rng = np.random.default_rng(seed)
        self.dt = 1.0 / tick_hz
        self.n_particles = particles
        self.frames = frames
        self.bb: dict = {"parcel": 7, "dropoff": "table_C"}
        self.messages: list[LogMessage] = []
        self.truth = Pose2D(1.0, 1.0, 0.0)
        self.goal = Pose2D(1.0, 1.0, 0.0)
        self.joints = np.zeros(5)
        self.new_frames: list[CameraFrame] = []
        self.t = 0.0
        self.root = self._build(parcels, drive_ticks, fail_last_place)
        self.tree = py_trees.trees.BehaviourTree(self.root)
        self.snap = py_trees.visitors.SnapshotVisitor()
        self.tree.visitors.append(self.snap)
        self.behaviours = list(self.root.iterate())[::-1]  # iterate() is post-order; make it pre-order below
        self.behaviours = _preorder(self.root)
        self.ids = {b.id: i for i, b in enumerate(self.behaviours)}

    # ------------------------------------------------------------ the tree
    def _leaf(self, name, skill, ticks, results=(Status.SUCCESS,)):
        return _Mock(name, skill, ticks, list(results), self)

    def _build(self, parcels, drive_ticks, fail_last_place):
        children = [self._leaf("localize_global", "localize_global", 60)]
        for k in range(parcels):
            go = py_trees.composites.Sequence(
                f"go_to_table_{k}",
                memory=True,
                children=[
                    self._leaf(f"plan_route_{k}a", "plan_route", 1),
                    self._leaf(f"follow_path_{k}a", "follow_path", drive_ticks),
                ],
            )
            attempt = py_trees.composites.Sequence(
                f"align_and_pick_{k}",
                memory=True,
                children=[
                    self._leaf(
                        f"align_{k}",
                        "align_with_aruco",
                        30,
                        [Status.FAILURE, Status.SUCCESS] if k == 0 else [Status.SUCCESS],
                    ),
                    self._leaf(f"pick_{k}", "pick", 40),
                ],
            )
            retry = py_trees.decorators.Retry(f"retry_{k}", attempt, 3)
            back = py_trees.composites.Sequence(
                f"go_to_dropoff_{k}",
                memory=True,
                children=[
                    self._leaf(f"plan_route_{k}b", "plan_route", 1),
                    self._leaf(f"follow_path_{k}b", "follow_path", drive_ticks),
                ],
            )
            place = self._leaf(
                f"place_{k}",
                "place",
                40,
                [Status.FAILURE] if (fail_last_place and k == parcels - 1) else [Status.SUCCESS],
            )
            children.append(
                py_trees.composites.Sequence(f"deliver_{k}", memory=True, children=[go, retry, back, place])
            )
        return py_trees.composites.Sequence("mission", memory=True, children=children)

    def nodes(self) -> list[NodeInfo]:
        """The tree as the builder describes it (with the kinds the real skills declare)."""
        out = []
        for i, b in enumerate(self.behaviours):
            kind = (
                "sequence"
                if isinstance(b, py_trees.composites.Sequence)
                else "retry"
                if isinstance(b, py_trees.decorators.Retry)
                else "skill"
            )
            out.append(
                NodeInfo(
                    id=i,
                    name=b.name,
                    kind=kind,
                    parent=self.ids[b.parent.id] if b.parent is not None else None,
                    children=tuple(self.ids[c.id] for c in b.children),
                    skill=getattr(b, "skill", None),
                    params={"attempts": 3} if kind == "retry" else {},
                    source=f"mission.yaml:{i + 1}:3",
                    kinds=_WRITTEN_KINDS.get(getattr(b, "skill", None), {}),
                )
            )
        return out

    # ---------------------------------------------------- the mocked world
    def on_start(self, b: _Mock) -> None:
        if b.skill == "plan_route":
            self.goal = Pose2D(
                float(self.rng.uniform(1, 9)), float(self.rng.uniform(1, 7)), float(self.rng.uniform(-3, 3))
            )
            n = 30
            xs = np.linspace(self.truth.x, self.goal.x, n)
            ys = np.linspace(self.truth.y, self.goal.y, n)
            self.bb["route"] = [Pose2D(float(x), float(y), 0.0) for x, y in zip(xs, ys)]
            self.messages.append(
                LogMessage("INFO", b.name, f"route of {n} poses to ({self.goal.x:.2f}, {self.goal.y:.2f})")
            )

    def on_tick(self, b: _Mock) -> None:
        if b.skill == "localize_global":
            p = self.rng.normal(
                [self.truth.x, self.truth.y, 0.0],
                [2.0 / b.count, 2.0 / b.count, 0.5 / b.count],
                size=(self.n_particles, 3),
            )
            self.bb["particles"] = p
            self.bb["robot_pose_est"] = Pose2D(*(float(v) for v in p.mean(axis=0)))
            self.bb["localized"] = b.count >= b.ticks
        elif b.skill == "follow_path":
            f = min(1.0, b.count / b.ticks)
            start = self.bb["route"][0]
            self.truth = Pose2D(
                start.x + f * (self.goal.x - start.x),
                start.y + f * (self.goal.y - start.y),
                math.atan2(self.goal.y - start.y, self.goal.x - start.x),
            )
            noise = self.rng.normal(0, [0.03, 0.03, 0.01])
            self.bb["robot_pose_est"] = Pose2D(
                self.truth.x + noise[0], self.truth.y + noise[1], self.truth.yaw + noise[2]
            )
            self.bb["path_progress"] = round(f, 4)
            if b.count == b.ticks // 2:  # an obstacle the map lacks, seen on the way
                known = self.bb.get("map_obstacles")
                seen = self.rng.uniform([1, 1], [9, 7], (8, 2))
                self.bb["map_obstacles"] = seen if known is None else np.vstack([known, seen])
        elif b.skill in ("pick", "place"):
            self.joints = self.joints + self.rng.normal(0, 0.02, 5)
            self.bb["gripper_closed"] = b.skill == "pick" and b.count > b.ticks // 2
        elif b.skill == "align_with_aruco":
            self.bb["marker_offset"] = [float(v) for v in self.rng.normal(0, 0.01, 3)]
            if self.frames and b.count % 5 == 0:
                K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
                self.new_frames.append(
                    CameraFrame(self.t, self.rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), K, np.eye(4))
                )

    # ----------------------------------------------------------- stepping
    def steps(self, max_ticks: int | None = None) -> Iterator[SyntheticStep]:
        n = 0
        while max_ticks is None or n < max_ticks:
            before = dict(self.bb)
            self.messages, self.new_frames = [], []
            self.t = n * self.dt
            self.tree.tick()
            visited = self.snap.visited
            nodes = tuple(
                NodeTick(self.ids[b.id], b.status.name, b.feedback_message) for b in self.behaviours if b.id in visited
            )
            written = {k: v for k, v in self.bb.items() if k not in before or before[k] is not v}
            rec = TickRecord(
                tick=n,
                t_s=round(self.t, 9),
                root_status=self.root.status.name,
                nodes=nodes,
                blackboard=written,
                messages=tuple(self.messages),
            )
            yield SyntheticStep(rec, self._telemetry(n), dict(self.bb))
            n += 1
            if self.root.status != Status.RUNNING:
                return

    def _telemetry(self, n: int) -> Telemetry:
        scan = None
        if n % 2 == 0:  # laser at 10 Hz when ticking at 20 Hz
            scan = LaserScan(
                self.t,
                -math.pi,
                2 * math.pi / 240,
                0.05,
                5.6,
                np.round(self.rng.uniform(0.3, 5.6, 240), 3),
                Pose2D(0.25, 0.0, 0.0),
            )
        T = np.eye(4)
        T[:2, 3] = (self.truth.x, self.truth.y)
        c, s = math.cos(self.truth.yaw), math.sin(self.truth.yaw)
        T[:2, :2] = [[c, -s], [s, c]]
        links = {}
        for i, name in enumerate(ARM_LINKS):
            L = T.copy()
            L[2, 3] = 0.1 + 0.05 * i + 0.01 * float(np.sum(self.joints[: min(i, 5)]))
            links[name] = L
        objects = {}
        for k in range(3):
            O = np.eye(4)
            O[:3, 3] = (2.0 + k, 3.0, 0.75)
            objects[f"parcel_{k}"] = O
        return Telemetry(
            t_s=self.t,
            scan=scan,
            joints=JointStates(
                self.t, tuple(f"arm_joint_{i + 1}" for i in range(5)), self.joints.copy(), np.zeros(5), 0.02
            ),
            new_frames=list(self.new_frames),
            robot_pose_true=self.truth,
            object_poses_true=objects,
            link_poses_true=links,
        )


def _preorder(root) -> list:
    out = []

    def visit(b):
        out.append(b)
        for c in b.children:
            visit(c)

    visit(root)
    return out


def synthetic_scene(seed: int = 0) -> Scene:
    """The 3D scene of :func:`synthetic_site`: four walls, the two tables,
    parcels 0-2 (the synthetic telemetry's ``parcel_<k>`` frames), an
    obstacle that appears at 5 s and a kidnap at 8 s."""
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
        locations={"home": Pose2D(1.0, 1.0, 0.0)},
        events=events,
        map_path=Path("synthetic.png"),
        marker_length_m=0.04,
        parcel_size_m=0.05,
    )


def synthetic_site(seed: int = 0) -> SiteInfo:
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
        locations={"home": Pose2D(1.0, 1.0, 0.0)},
        tables=tables,
        marker_length_m=0.04,
    )


def record_synthetic(
    path, seed: int = 1, threaded: bool = True, max_ticks: int | None = None, process: bool = False, **mission_kw
):
    """Record a synthetic mission into ``path`` (with a ProcessRecorder if
    ``process``); returns (nodes, records as the log keeps them)."""
    import dataclasses

    from .process import ProcessRecorder
    from .recorder import McapRecorder
    from .values import as_logged

    m = SyntheticMission(seed=seed, **mission_kw)
    meta = {"mission": "mission: synthetic\n", "seed": seed, "scene": "synthetic"}
    world = {"scene": synthetic_scene(seed), "robot_urdf": ROBOT_URDF}
    rec = (
        ProcessRecorder(path, meta, synthetic_site(seed), **world)
        if process
        else McapRecorder(path, meta, synthetic_site(seed), threaded=threaded, **world)
    )
    nodes = m.nodes()
    rec.write_structure(nodes, 0.0)
    records = []
    last = None
    for step in m.steps(max_ticks):
        rec.write_tick(step.record, step.telemetry, step.blackboard)
        records.append(dataclasses.replace(step.record, blackboard=as_logged(step.record.blackboard)))
        last = step.record
    status = last.root_status if last is not None and last.root_status != "RUNNING" else "INTERRUPTED"
    rec.close({"status": status, "reason": "synthetic"})
    return nodes, records
