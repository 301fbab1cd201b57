"""Manipulation benchmark: align / pick / place success and accuracy, and
ArUco detection speed. Prints one JSON object.

Backend: the kinematic fake World of tests/unit/test_manipulation_skills.py
(exact base motion, first-order arm, OpenCV-rendered marker, friction-free
"held while closed on it" gripper) until the SAPIEN world has an arm and a
camera; the JSON says which backend produced the numbers.
Trials: the robot at a random offset (+-0.15 m, +-10 deg) from table_A's
approach pose, parcel 7 at a random yaw; align, pick, drive to table_C,
place. Ground truth grades; the skills never see it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np
import py_trees

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "unit"))
import test_manipulation_skills as fake  # noqa: E402

from reparto.framework.world import Pose2D  # noqa: E402
from reparto.skills.align_with_aruco import AlignWithAruco  # noqa: E402
from reparto.skills.lib.fiducials import MarkerDetector, render_marker_image  # noqa: E402
from reparto.skills.pick import Pick  # noqa: E402
from reparto.skills.place import Place  # noqa: E402
from py_trees.common import Status  # noqa: E402


def trial(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    py_trees.blackboard.Blackboard.clear()
    dx, dy = rng.uniform(-0.15, 0.15, 2)
    dyaw = math.radians(rng.uniform(-10, 10))
    world = fake._world(seed, dx, dy, dyaw, parcel_yaw=float(rng.uniform(-0.3, 0.3)))
    out = {"align": False, "pick": False, "place": False, "place_error_m": None}
    align = fake._make(AlignWithAruco, world, marker_id=7)
    out["align"] = fake._run(align, world) == Status.SUCCESS
    out["align_reason"] = align.failure_reason
    if not out["align"]:
        return out
    pick = fake._make(Pick, world, marker_id=7)
    out["pick"] = fake._run(pick, world) == Status.SUCCESS
    out["pick_reason"] = pick.failure_reason
    if not out["pick"]:
        return out
    world.drive_to(fake.TABLES["table_C"].approach)
    bb = py_trees.blackboard.Client(name="localizer")
    bb.register_key("robot_pose_est", access=py_trees.common.Access.WRITE)
    place = fake._make(Place, world, target="table_C")
    out["place"] = fake._run(place, world, bb=lambda: bb.set("robot_pose_est", world.base)) == Status.SUCCESS
    out["place_reason"] = place.failure_reason
    t = fake.TABLES["table_C"]
    out["place_error_m"] = float(np.linalg.norm(world.T_world_parcel[:2, 3] - np.asarray(t.place_center_xy_m)))
    return out


def detect_ms(n: int = 60) -> dict:
    rng = np.random.default_rng(0)
    det = MarkerDetector()
    times, errs = [], []
    for _ in range(n):
        T = np.eye(4)
        from scipy.spatial.transform import Rotation
        T[:3, :3] = (Rotation.from_euler("x", 180, degrees=True) * Rotation.from_euler("xyz", rng.uniform(-25, 25, 3), degrees=True)).as_matrix()
        T[:3, 3] = [rng.uniform(-0.04, 0.04), rng.uniform(-0.03, 0.03), 0.30]
        img = render_marker_image(7, 0.03, T, fake.K)
        t0 = time.perf_counter()
        d = det.find(img, 7, fake.K, 0.03)
        times.append((time.perf_counter() - t0) * 1000)
        if d is not None:
            errs.append(float(np.linalg.norm(d.T_camera_marker[:3, 3] - T[:3, 3])))
    return {"detect_ms": float(np.median(times)), "detect_ms_p95": float(np.percentile(times, 95)),
            "pose_error_m_at_0.30m": float(np.median(errs)), "detected_rate": len(errs) / n}


def main(trials: int = 40) -> None:
    t0 = time.perf_counter()
    results = [trial(1000 + i) for i in range(trials)]
    errs = [r["place_error_m"] for r in results if r["place"]]
    fails = {}
    for r in results:
        for k in ("align", "pick", "place"):
            if not r[k] and r.get(f"{k}_reason"):
                fails[f"{k}:{r[f'{k}_reason']}"] = fails.get(f"{k}:{r[f'{k}_reason']}", 0) + 1
                break
    n_align = sum(r["align"] for r in results)
    n_pick = sum(r["pick"] for r in results)
    out = {
        "manipulation": {"backend": "kinematic_fake", "trials": trials, "wall_s": round(time.perf_counter() - t0, 1), "failures": fails},
        "align": {"success_rate": n_align / trials},
        "pick": {"success_rate": n_pick / max(n_align, 1), "success_rate_end_to_end": n_pick / trials},
        "place": {"success_rate": sum(r["place"] for r in results) / max(n_pick, 1),
                  "error_m": float(np.mean(errs)) if errs else None, "error_m_max": float(np.max(errs)) if errs else None},
        "vision": detect_ms(),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
