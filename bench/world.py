"""Benchmark of the SAPIEN youBot world (prints one JSON object).

What a mission pays for the world, measured on the office scene:

* ``physics_steps_per_s``: PhysX substeps per wall second with the base
  driving and the arm holding a pose (the backend's inner loop);
* ``scan_ms``: one 240-beam laser scan by PhysX raycasts;
* ``frame_ms``: one 640x480 wrist-camera frame after the first (the first
  compiles shaders: ``first_frame_s``);
* ``rtf_idle``: real-time factor of the runner's loop with no skills: step
  0.05 s, read odometry and scan, fetch telemetry, at the default 200 Hz
  physics and 10 Hz laser; beside it the same loop at 100, 250 and 500 Hz
  physics and with the laser at 40 Hz, as ratios to the default, so the
  choice of rates can be judged on the same machine in the same run.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from reparto.framework.scene import load_scene  # noqa: E402
from reparto.framework.sim import make_backend  # noqa: E402
from reparto.framework.world import BodyTwist  # noqa: E402


def rtf(scene, seconds: float = 20.0, **options) -> float:
    b = make_backend(scene, seed=0, **options)
    b.world.set_base_twist(BodyTwist(0.3, 0.0, 0.15))
    b.world.set_arm_targets(np.array([0.0, 0.4, 0.8, 1.2, 0.0]))
    n = int(seconds / 0.05)
    t0 = time.perf_counter()
    for _ in range(n):
        b.step(0.05)
        b.world.odometry()
        b.world.laser_scan()
        b.telemetry()
    wall = time.perf_counter() - t0
    b.close()
    return seconds / wall


def main() -> None:
    scene = load_scene(ROOT / "scenes" / "office.yaml")
    b = make_backend(scene, seed=0)
    b.world.set_base_twist(BodyTwist(0.3, 0.0, 0.15))
    b.world.set_arm_targets(np.array([0.0, 0.4, 0.8, 1.2, 0.0]))
    steps = 4000
    t0 = time.perf_counter()
    b.step(steps / b.physics_hz)  # one call: substeps only (+1 odometry update, a few scans)
    physics_steps_per_s = steps / (time.perf_counter() - t0)

    pose = b.truth.robot_pose()
    reps = 200
    t0 = time.perf_counter()
    for _ in range(reps):
        b._laser.scan(pose, 0.0)
    scan_ms = (time.perf_counter() - t0) / reps * 1e3

    t0 = time.perf_counter()
    b.world.capture_frame()
    first_frame_s = time.perf_counter() - t0
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        b.step(0.05)
        b.world.capture_frame()
    frame_ms = (time.perf_counter() - t0) / reps * 1e3
    b.close()

    base = rtf(scene)
    variants = {f"physics_{hz}hz": rtf(scene, physics_hz=hz) for hz in (100, 250, 500)}
    variants["laser_40hz"] = rtf(scene, laser_rate_hz=40.0)
    out = {"world": {
        "physics_steps_per_s": round(physics_steps_per_s, 1),
        "scan_ms": round(scan_ms, 3),
        "frame_ms": round(frame_ms, 2),
        "first_frame_s": round(first_frame_s, 2),
        "rtf_idle": round(base, 1),
        "rtf_ratio_vs_default": {k: round(v / base, 3) for k, v in variants.items()},
        "config": {"physics_hz": 200, "laser_hz": 10, "laser_beams": 240, "control_dt_s": 0.05},
    }}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
