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

Timed figures are medians with their spread (``bench/_stats.py``);
``config`` is read from the backend that was measured.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
DT_S = 0.05

from _stats import figure  # noqa: E402
from reparto.framework.scene import load_scene  # noqa: E402
from reparto.framework.sim import make_backend  # noqa: E402
from reparto.framework.world import BodyTwist  # noqa: E402


def rtf(scene, seconds: float = 20.0, **options) -> float:
    b = make_backend(scene, seed=0, **options)
    b.world.set_base_twist(BodyTwist(0.3, 0.0, 0.15))
    b.world.set_arm_targets(np.array([0.0, 0.4, 0.8, 1.2, 0.0]))
    n = int(seconds / DT_S)
    t0 = time.perf_counter()
    for _ in range(n):
        b.step(DT_S)
        b.world.odometry()
        b.world.laser_scan()
        b.telemetry()
    wall = time.perf_counter() - t0
    b.close()
    return seconds / wall


def config_of(b) -> dict:
    """The world's actual settings, read from the backend that was measured."""
    laser = b._laser.cfg
    return {
        "physics_hz": b.physics_hz,
        "laser_hz": laser.rate_hz,
        "laser_beams": laser.beams,
        "laser_range_max_m": laser.range_max_m,
        "laser_noise_std_m": laser.noise_std_m,
        "camera_size": list(b._camera_size),
        "control_dt_s": DT_S,
    }


def main() -> None:
    scene = load_scene(ROOT / "scenes" / "office.yaml")
    b = make_backend(scene, seed=0)
    b.world.set_base_twist(BodyTwist(0.3, 0.0, 0.15))
    b.world.set_arm_targets(np.array([0.0, 0.4, 0.8, 1.2, 0.0]))
    out: dict = {}
    steps = 800
    rates = []
    for _ in range(5):
        t0 = time.perf_counter()
        b.step(steps / b.physics_hz)  # one call: substeps only (+1 odometry update, a few scans)
        rates.append(steps / (time.perf_counter() - t0))
    figure(out, "physics_steps_per_s", rates, higher_is_better=True)

    pose = b.truth.robot_pose()
    scans = []
    for _ in range(10):
        t0 = time.perf_counter()
        for _ in range(20):
            b._laser.scan(pose, 0.0)
        scans.append((time.perf_counter() - t0) / 20 * 1e3)
    figure(out, "scan_ms", scans, higher_is_better=False)

    t0 = time.perf_counter()
    b.world.capture_frame()
    first_frame_s = time.perf_counter() - t0
    frames = []
    for _ in range(20):
        b.step(DT_S)
        t0 = time.perf_counter()
        b.world.capture_frame()
        frames.append((time.perf_counter() - t0) * 1e3)
    figure(out, "frame_ms", frames, higher_is_better=False)
    config = config_of(b)
    b.close()

    # the loop at the default rates and its variants, interleaved, three rounds:
    # each variant's ratio is the median of its rounds over the median default;
    # physics rates are whole multiples of the 20 Hz step (the backend refuses others)
    variants = {
        "default": {},
        **{f"physics_{hz}hz": {"physics_hz": hz} for hz in (100, 400, 500)},
        "laser_40hz": {"laser_rate_hz": 40.0},
    }
    samples: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(3):
        for name, options in variants.items():
            samples[name].append(rtf(scene, **options))
    base = figure(out, "rtf_idle", samples.pop("default"), higher_is_better=True)
    out["first_frame_s"] = round(first_frame_s, 2)
    out["rtf_ratio_vs_default"] = {k: round(statistics.median(v) / base, 3) for k, v in samples.items()}
    out["config"] = config
    print(json.dumps({"world": out}))


if __name__ == "__main__":
    main()
