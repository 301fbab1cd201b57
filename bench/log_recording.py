"""Benchmark of the MCAP log: size, write cost per tick, seek time in a long log.

Prints one JSON object: {"log": {...}}. The ticks are the scripted
delivery's (bench/_scripted_delivery.py: the real runner ticking scripted
skills on a world stub; 38 nodes, 20 Hz ticks, 240-beam scans at 10 Hz,
1000 particles refreshed at 10 Hz for the whole run, joints, 7 arm links and
3 parcels on /tf), no camera images. Same input for every variant, side by
side in one run:

* ``write_us_per_tick``: main-thread cost of write_tick with the default
  background writer; ``write_us_per_tick_unthreaded``: framing and zstd on
  the tick's thread; ``write_us_per_tick_threaded_incl_drain``: the
  threaded variant's wall time including waiting for the writer at close.
* ``overhead_fraction_synthetic``: (mission with logging - mission without)
  / mission without, where "mission" is the scripted delivery run by the
  runner (without observers it builds no tick records); a real mission (physics, MCL, rendering) costs far more per tick,
  so this is a pessimistic bound. The real-mission figure is
  ``log.overhead_fraction`` (added by the runner's benchmark).
* ``mb_per_min_no_images``: file size per minute of sim time.
* the log process's two inputs, side by side on the same ticks:
  ``send_us_per_tick_whole_tick`` pickles what the mission process sent
  before (the tick record with its blackboard writes, the telemetry, and
  the blackboard values the recorder reads: 1000-particle arrays, scans,
  link poses every tick), ``send_us_per_tick_selected`` runs the selector
  and pickles its :class:`LoggedTick` (what it sent until now),
  ``send_us_per_tick_selected_wire`` the same through
  ``reparto.framework.log.wire`` (what it sends now);
  ``send_bytes_per_tick_*`` the pickled sizes.
* the two protobuf encoders, side by side: ``encode_us_protobuf`` (Python
  protobuf classes of foxglove-schemas-protobuf, as written through
  mcap-protobuf-support) and ``encode_us_foxglove_sdk`` (foxglove-sdk's
  compiled message classes) for a 240-beam scan, ten transforms and a pose.
* ``seek_ms_1h``: in a one-hour log (72 000 ticks), median time to fetch a
  random tick and the blackboard at it (``seek_ms_1h_max`` the worst of
  20); ``open_ms_1h`` the cost of opening it (summary, metadata).
"""

from __future__ import annotations

import json  # noqa: E402
import os
import sys
import tempfile
import time

import numpy as np  # noqa: E402
from reparto.framework.log import LogReader, McapRecorder
from reparto.framework.log.frames import robot_frames
from reparto.framework.observer import TickObserver

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__))))
from _scripted_delivery import Step, delivery_site, run_delivery  # noqa: E402
from _stats import figure  # noqa: E402


class Tracking(TickObserver):
    """Hands ``observer`` each tick with particles refreshed at 10 Hz
    throughout (as a tracking MCL would), not only while localizing; keeps
    the steps when ``keep``."""

    def __init__(self, observer: TickObserver | None, seed: int, keep: bool = False):
        self.observer, self.keep = observer, keep
        self.needs_telemetry = observer is not None or keep
        self.rng = np.random.default_rng(seed)
        self.particles = None
        self.nodes: list = []
        self.steps: list[Step] = []

    def on_structure(self, nodes, t_s) -> None:
        self.nodes = list(nodes)
        if self.observer is not None:
            self.observer.on_structure(nodes, t_s)

    def on_tick(self, record, telemetry, blackboard) -> None:
        if record.tick % 2 == 0:
            self.particles = self.rng.normal(5.0, 0.2, (1000, 3))
        bb = dict(blackboard.items())
        bb["particles"] = self.particles
        if self.observer is not None:
            self.observer.on_tick(record, telemetry, bb)
        if self.keep:
            self.steps.append(Step(record, telemetry, bb))

    def on_close(self, outcome) -> None:
        if self.observer is not None:
            self.observer.on_close(outcome)


def drive_ticks(n_ticks: int) -> int:
    """Ticks of each drive leg, so that the three-parcel delivery (six legs
    and its other steps) outlasts ``n_ticks``: the log is cut at ``n_ticks``."""
    return max(50, n_ticks // 6)


def steps(n_ticks: int, seed: int = 0) -> tuple[list, list[Step]]:
    """The tree and the first ``n_ticks`` steps of the scripted delivery, particles at 10 Hz."""
    kept = Tracking(None, seed, keep=True)
    run_delivery([kept], seed, max_ticks=n_ticks, parcels=3, drive_ticks=drive_ticks(n_ticks))
    return kept.nodes, kept.steps


def write_cost(path: str, nodes: list, pre: list[Step], threaded: bool) -> tuple[float, float]:
    rec = McapRecorder(path, {"bench": "1"}, delivery_site(0), threaded=threaded)
    rec.write_structure(nodes, 0.0)
    t0 = time.perf_counter()
    for s in pre:
        rec.write_tick(s.record, s.telemetry, s.blackboard)
    t1 = time.perf_counter()
    rec.close({"status": "SUCCESS", "reason": "bench"})
    t2 = time.perf_counter()
    return (t1 - t0) / len(pre) * 1e6, (t2 - t0) / len(pre) * 1e6


def mission_wall(path: str | None, n: int) -> float:
    """Wall time of ``n`` ticks of the scripted delivery run by the runner,
    logged to ``path`` or (None) with no observer at all."""
    rec = McapRecorder(path, {"bench": "1"}, delivery_site(0)) if path else None
    observers = [Tracking(rec, seed=1)] if rec is not None else []
    t0 = time.perf_counter()
    run_delivery(observers, 1, max_ticks=n, parcels=3, drive_ticks=drive_ticks(n))
    return time.perf_counter() - t0


def send_cost(pre: list) -> dict:
    """Per tick, what the mission's thread pays to hand a tick to the log
    process: the whole tick (as before) vs the selection (now)."""
    import pickle

    from reparto.framework.log import wire
    from reparto.framework.log.selection import TickSelector

    def whole():
        sent: dict = {}
        for s in pre:
            part = {"robot_pose_est": s.blackboard.get("robot_pose_est")}
            for key in ("particles", "route"):
                v = s.blackboard.get(key)
                if v is not None and sent.get(key) is not v:
                    sent[key] = part[key] = v
            yield pickle.dumps(("tick", s.record, s.telemetry, part, False), protocol=pickle.HIGHEST_PROTOCOL)

    def selected():
        select = TickSelector()
        for s in pre:
            yield pickle.dumps(("tick", select(s.record, s.telemetry, s.blackboard)), protocol=pickle.HIGHEST_PROTOCOL)

    def selected_wire():
        select = TickSelector()
        for s in pre:
            yield wire.dumps(("tick", select(s.record, s.telemetry, s.blackboard)))

    out = {}
    for _round in range(2):  # alternated, the faster of two rounds each
        for name, fn in (("whole_tick", whole), ("selected", selected), ("selected_wire", selected_wire)):
            t0 = time.perf_counter()
            n_bytes = sum(len(b) for b in fn())
            us = (time.perf_counter() - t0) / len(pre) * 1e6
            out[f"send_us_per_tick_{name}"] = min(us, out.get(f"send_us_per_tick_{name}", us))
            out[f"send_bytes_per_tick_{name}"] = n_bytes / len(pre)
    return out


def encoder_cost(n: int = 2000) -> dict:
    """A 240-beam scan, ten transforms and a pose, encoded ``n`` times by
    each protobuf implementation (alternated, the faster of two rounds)."""
    import foxglove.messages as sdk
    from reparto.framework.log import foxglove as fx
    from reparto.framework.world import LaserScan, Pose2D

    rng = np.random.default_rng(0)
    scan = LaserScan(1.0, -2.0, 4.0 / 240, 0.05, 5.6, rng.uniform(0.3, 5.0, 240), Pose2D(0.2, 0.0, 0.0))
    Ts = [np.eye(4) for _ in range(10)]
    pose = Pose2D(1.0, 2.0, 0.3)

    def with_protobuf():
        fx.laser_scan(scan, robot_frames().laser).SerializeToString()
        fx.frame_transforms(
            [fx.frame_transform(1.0, "base_link", f"link_{i}", T) for i, T in enumerate(Ts)]
        ).SerializeToString()
        fx.pose_in_frame(1.0, pose).SerializeToString()

    def with_sdk():
        ts = sdk.Timestamp(sec=1, nsec=0)
        sdk.LaserScan(
            timestamp=ts,
            frame_id="laser_link",
            pose=sdk.Pose(position=sdk.Vector3(x=0, y=0, z=0), orientation=sdk.Quaternion(x=0, y=0, z=0, w=1)),
            start_angle=scan.angle_min_rad,
            end_angle=scan.angle_min_rad + scan.angle_increment_rad * 239,
            ranges=scan.ranges_m.tolist(),
        ).encode()
        tfs = []
        for i, T in enumerate(Ts):
            x, y, z, w = fx.matrix_quaternion(T[:3, :3])
            tfs.append(
                sdk.FrameTransform(
                    timestamp=ts,
                    parent_frame_id="base_link",
                    child_frame_id=f"link_{i}",
                    translation=sdk.Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                    rotation=sdk.Quaternion(x=x, y=y, z=z, w=w),
                )
            )
        sdk.FrameTransforms(transforms=tfs).encode()
        q = fx.yaw_quaternion(pose.yaw)
        sdk.PoseInFrame(
            timestamp=ts,
            frame_id="world",
            pose=sdk.Pose(
                position=sdk.Vector3(x=pose.x, y=pose.y, z=0.0), orientation=sdk.Quaternion(x=0, y=0, z=q.z, w=q.w)
            ),
        ).encode()

    out: dict = {}
    for _round in range(2):
        for name, fn in (("protobuf", with_protobuf), ("foxglove_sdk", with_sdk)):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            us = (time.perf_counter() - t0) / n * 1e6
            out[f"encode_us_{name}"] = min(us, out.get(f"encode_us_{name}", us))
    return out


def main() -> None:
    out: dict = {}
    with tempfile.TemporaryDirectory() as d:
        nodes, pre = steps(4000)
        a = write_cost(f"{d}/a.mcap", nodes, pre, True)
        out["write_us_per_tick"], out["write_us_per_tick_threaded_incl_drain"] = a
        out["write_us_per_tick_unthreaded"], _ = write_cost(f"{d}/b.mcap", nodes, pre, False)
        out.update(send_cost(pre[:2000]))
        out.update(encoder_cost())
        minutes = pre[-1].record.t_s / 60.0
        out["mb_per_min_no_images"] = os.path.getsize(f"{d}/b.mcap") / 1e6 / minutes
        del pre

        n = 3000
        bare = min(mission_wall(None, n) for _ in range(2))
        logged = min(mission_wall(f"{d}/c.mcap", n) for _ in range(2))
        out["overhead_fraction_synthetic"] = (logged - bare) / bare
        out["synthetic_mission_us_per_tick"] = bare / n * 1e6

        hour = 72000
        path = f"{d}/hour.mcap"
        rec = McapRecorder(path, {"bench": "1h"}, delivery_site(0))
        outcome = run_delivery([Tracking(rec, seed=2)], 2, max_ticks=hour, parcels=3, drive_ticks=drive_ticks(hour))
        with LogReader(path) as log:
            last = log.tick(log.last_tick())
        assert last.tick == outcome.ticks - 1 == hour - 1, (last.tick, outcome.ticks)
        out["hour_log_mb"] = os.path.getsize(path) / 1e6
        out["mb_per_min_no_images_1h"] = out["hour_log_mb"] / (last.t_s / 60.0)
        t0 = time.perf_counter()
        log = LogReader(path)
        out["open_ms_1h"] = (time.perf_counter() - t0) * 1e3
        rng = np.random.default_rng(7)
        times = []
        for n_tick in rng.integers(0, last.tick, 20):
            t0 = time.perf_counter()
            tick = log.tick(int(n_tick))
            log.blackboard_at(tick.t_s)
            times.append((time.perf_counter() - t0) * 1e3)
            assert tick.tick == n_tick
        log.close()
        seek: dict = {}
        figure(seek, "seek_ms_1h", times, higher_is_better=False)
        out["seek_ms_1h_max"] = float(np.max(times))
    result = {k: round(v, 4) for k, v in out.items()}
    result.update(seek)
    print(json.dumps({"log": result}))


if __name__ == "__main__":
    sys.exit(main())
