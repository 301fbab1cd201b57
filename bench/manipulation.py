"""Manipulation benchmark on the SAPIEN youBot: align / pick / place success
and accuracy, ArUco detection and wrist-camera render times. Prints one
JSON object.

Trials: a fresh SAPIEN office per seed, the robot stopped at a random
offset from table_A's approach pose (sideways +-0.15 m, backwards 0..0.15 m,
heading +-10 deg: forward offsets would put the bumper into the table,
whose edge is 0.03 m ahead of the approach pose). The skills run as a
mission would tick them, at 20 Hz: localize_global (local, around table_A),
align_with_aruco, pick (first attempt only: no retry), plan_route +
follow_path to table_C, place. Ground truth grades; the skills never see it:

- align succeeds when the skill says so *and* the true parcel is within
  1.5 cm sideways / 2 cm along the heading of the grasp spot (skill
  tolerances 1 / 1.5 cm plus the marker estimate's error);
- pick succeeds when the skill says so and the parcel truly rests on the
  rear platform;
- place succeeds when the skill says so and the parcel truly rests on
  table_C's top *inside its place region*; place.error_m: true parcel
  centre vs. the region's centre (over every place the skill reported done).

Usage: python bench/manipulation.py [--trials N] [--physics-hz HZ]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import py_trees
from py_trees.common import Status
from reparto.framework.scene import load_scene
from reparto.framework.sim import SimBackend
from reparto.framework.testing import make_skill
from reparto.framework.world import Pose2D
from reparto.skills.align_with_aruco import AlignWithAruco
from reparto.skills.follow_path import FollowPath
from reparto.skills.lib.arm_motion import look_pose_rad
from reparto.skills.lib.fiducials import MarkerDetector
from reparto.skills.localize_global import LocalizeGlobal
from reparto.skills.pick import Pick
from reparto.skills.place import Place
from reparto.skills.plan_route import PlanRoute

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "office.yaml"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _stats import figure  # noqa: E402

DT_S = 0.05


class Harness:
    """Ticks single skills against one backend the way the runner does:
    shared services called before every tick, the world stepped after."""

    def __init__(self, backend):
        self.b = backend
        self.services: dict = {}
        self.ticks = 0

    def run(self, cls, max_s: float = 240.0, **params):
        skill = make_skill(cls, self.b.world, services=self.services, **params)
        for _ in range(int(max_s / DT_S)):
            for callback in list(self.services.values()):
                callback()
            skill.tick_once()
            self.ticks += 1
            if skill.status != Status.RUNNING:
                break
            self.b.step(DT_S)
        return skill.status == Status.SUCCESS, skill.failure_reason or (
            "" if skill.status == Status.SUCCESS else "ticks"
        )


def parcel_in_base(b) -> np.ndarray:
    return np.linalg.inv(b.truth.robot_pose().matrix()) @ b.truth.object_poses()["parcel_7"]


def trial(scene, seed: int, physics_hz: float) -> dict:
    rng = np.random.default_rng(seed)
    py_trees.blackboard.Blackboard.clear()
    site = scene.site_info()
    off = Pose2D(
        float(rng.uniform(-0.15, 0.0)), float(rng.uniform(-0.15, 0.15)), math.radians(float(rng.uniform(-10, 10)))
    )
    b = SimBackend(scene, seed, site.tables["table_A"].approach.compose(off), physics_hz=physics_hz)
    h = Harness(b)
    info = b.world.robot()
    out = {
        "seed": seed,
        "offset": [round(off.x, 3), round(off.y, 3), round(math.degrees(off.yaw), 1)],
        "align": False,
        "pick": False,
        "place": False,
        "place_error_m": None,
    }
    t0 = time.perf_counter()
    ok, why = h.run(LocalizeGlobal, mode="local", initial_pose="table_A", initial_std_m=0.1, initial_std_yaw_rad=0.2)
    if not ok:
        out["reason"] = f"localize:{why}"
        return _close(b, h, out, t0)
    ok, why = h.run(AlignWithAruco, marker_id=7)
    rel = parcel_in_base(b)
    goal_x = info.T_base_armbase[0, 3] + AlignWithAruco.params["reach_m"].default
    out["align_error_m"] = [round(float(rel[0, 3] - goal_x), 4), round(float(rel[1, 3] - info.T_base_armbase[1, 3]), 4)]
    out["align"] = ok and abs(out["align_error_m"][0]) <= 0.02 and abs(out["align_error_m"][1]) <= 0.015
    if not out["align"]:
        out["reason"] = f"align:{why or 'off_target'}"
        return _close(b, h, out, t0)
    ok, why = h.run(Pick, marker_id=7)
    rel = parcel_in_base(b)
    plat = info.T_base_platform
    on_platform = (
        np.all(np.abs(rel[:2, 3] - plat[:2, 3]) < np.asarray(info.extras["platform_size_xy_m"]) / 2)
        and abs(rel[2, 3] - plat[2, 3] - scene.parcel_size_m / 2) < 0.004
    )
    out["pick"] = bool(ok and on_platform)
    if not out["pick"]:
        out["reason"] = f"pick:{why or 'not_on_platform'}"
        return _close(b, h, out, t0)
    for cls, params in ((PlanRoute, {"goal": "table_C"}), (FollowPath, {}), (Place, {"target": "table_C"})):
        ok, why = h.run(cls, **params)
        if not ok:
            out["reason"] = f"{cls.name}:{why}"
            break
    out["place"] = ok
    P = b.truth.object_poses()["parcel_7"]
    table = site.tables["table_C"]
    on_top = abs(P[2, 3] - table.top_height_m - scene.parcel_size_m / 2) < 0.004
    in_region = bool(
        np.all(np.abs(P[:2, 3] - np.asarray(table.place_center_xy_m)) <= np.asarray(table.place_size_xy_m) / 2)
    )
    if ok:
        out["place_error_m"] = float(np.linalg.norm(P[:2, 3] - np.asarray(table.place_center_xy_m)))
    if ok and not on_top:
        out["place"], out["reason"] = False, "place:not_on_table"
    elif ok and not in_region:
        out["place"], out["reason"] = False, "place:outside_place_region"
    return _close(b, h, out, t0)


def _close(b, h, out, t0) -> dict:
    out["sim_s"] = round(b.world.time_s(), 2)
    out["wall_s"] = round(time.perf_counter() - t0, 2)
    out["frames"] = [f.rgb for f in b.telemetry().new_frames]
    b.close()
    return out


def vision(scene, frames, K_by_shape) -> dict:
    """ArUco detection + pose per frame on the trials' real wrist frames,
    and the render time of one frame at two camera sizes."""
    det = MarkerDetector()
    times, found = [], 0
    for rgb in frames:
        K = K_by_shape[rgb.shape[:2]]
        t0 = time.perf_counter()
        d = det.find(rgb, 7, K, scene.marker_length_m)
        times.append((time.perf_counter() - t0) * 1000.0)
        found += d is not None
    out = {
        "detect_ms_p95": round(float(np.percentile(times, 95)), 2) if times else None,
        "frames": len(frames),
        "marker_found_rate": round(found / max(len(frames), 1), 3),
    }
    if times:
        figure(out, "detect_ms", times, higher_is_better=False)
    for w, hgt in ((640, 480), (320, 240)):
        b = SimBackend(scene, 0, "table_A", camera_size=(w, hgt))
        b.world.set_arm_targets(look_pose_rad(b.world.robot()))
        for _ in range(30):
            b.step(DT_S)
        b.world.capture_frame()  # the first frame of a process compiles shaders (seconds)
        ts = []
        for _ in range(10):
            t0 = time.perf_counter()
            b.world.capture_frame()
            ts.append((time.perf_counter() - t0) * 1000.0)
        figure(out, f"render_ms_{w}x{hgt}", ts, higher_is_better=False)
        b.close()
    return out


def camera_K(scene) -> dict:
    b = SimBackend(scene, 0, "table_A")
    K = b.world.capture_frame().K
    b.close()
    return {(480, 640): K}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--physics-hz", type=float, default=200.0)
    args = ap.parse_args()
    scene = load_scene(SCENE)
    t_all = time.perf_counter()
    K_by_shape = camera_K(scene)  # also pays the one-off shader compilation outside the trials
    results = [trial(scene, 1000 + i, args.physics_hz) for i in range(args.trials)]
    frames = [f for r in results for f in r.pop("frames")]
    n = args.trials
    n_align = sum(r["align"] for r in results)
    n_pick = sum(r["pick"] for r in results)
    n_place = sum(r["place"] for r in results)
    errs = [r["place_error_m"] for r in results if r["place_error_m"] is not None]
    fails: dict[str, int] = {}
    for r in results:
        if "reason" in r:
            fails[r["reason"]] = fails.get(r["reason"], 0) + 1
    align_err = np.array([r["align_error_m"] for r in results if "align_error_m" in r])
    sim_s, wall_s = sum(r["sim_s"] for r in results), sum(r["wall_s"] for r in results)
    out = {
        "manipulation": {
            "backend": "sapien",
            "trials": n,
            "physics_hz": args.physics_hz,
            "failures": fails,
            "trial_sim_s_mean": round(sim_s / n, 1),
            "trial_wall_s_mean": round(wall_s / n, 2),
            "real_time_factor_overall": round(sim_s / wall_s, 1),
        },
        "align": {
            "success_rate": n_align / n,
            "true_error_m_max": [round(float(v), 4) for v in np.abs(align_err).max(axis=0)] if len(align_err) else None,
        },
        "pick": {"success_rate": n_pick / max(n_align, 1), "success_rate_end_to_end": n_pick / n},
        "place": {
            "success_rate": n_place / max(n_pick, 1),
            "error_m": float(np.mean(errs)) if errs else None,
            "error_m_max": float(np.max(errs)) if errs else None,
        },
        "vision": vision(scene, frames, K_by_shape),
    }
    figure(
        out["manipulation"],
        "real_time_factor",
        [r["sim_s"] / r["wall_s"] for r in results if r["wall_s"] > 0],
        higher_is_better=True,
    )
    out["manipulation"]["bench_wall_s"] = round(time.perf_counter() - t_all, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
