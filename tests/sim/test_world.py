"""The SAPIEN youBot world: stepping, sensors, odometry, truth separation.

These tests need SAPIEN and a Vulkan renderer (lavapipe on a CPU). Where the
renderer is missing they ERROR, on purpose: a CI machine without one must
go red, not quietly skip the simulator. Do not turn that into a skip;
``make renderer`` (or ``make test``) installs it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reparto.framework.narrow_world import WORLD_METHODS
from reparto.framework.reach import find_path
from reparto.framework.scene import Box, Scene
from reparto.framework.sim import SimBackend, SimTruth, make_backend
from reparto.framework.sim import youbot as yb
from reparto.framework.world import BodyTwist, GroundTruth, Pose2D, World
from world_grading import expected_ranges

pytestmark = pytest.mark.world


@pytest.fixture(scope="module")
def home_backend(office):
    b = make_backend(office, seed=3, laser_noise_std_m=0.0)
    yield b
    b.close()


def test_world_builds_and_steps_headless(home_backend):
    b = home_backend
    assert isinstance(b.world, World) and isinstance(b.truth, GroundTruth)
    t0 = b.world.time_s()
    b.step(0.05)
    assert b.world.time_s() == pytest.approx(t0 + 0.05)
    start = b.model.locations["home"]
    p = b.truth.robot_pose()
    assert (p.x, p.y, p.yaw) == pytest.approx((start.x, start.y, start.yaw), abs=1e-4)
    assert not b.truth.in_collision()
    tel = b.telemetry()
    assert tel.scan is not None and tel.odometry is not None and tel.joints is not None
    assert set(tel.object_poses_true) == {"parcel_7", "parcel_12"}
    assert "gripper_tcp" in tel.link_poses_true
    # the truth's poses are read when looked at, and are this step's
    np.testing.assert_array_equal(tel.link_poses_true["gripper_tcp"], b.truth.link_poses()["gripper_tcp"])
    late = b.telemetry()
    b.step(0.05)
    with pytest.raises(RuntimeError, match="after the world stepped"):
        dict(late.object_poses_true)


def test_laser_sees_walls_where_the_geometry_says(home_backend, office):
    b = home_backend
    scan = b.world.laser_scan()
    assert len(scan.ranges_m) == 240
    assert scan.angle_min_rad == pytest.approx(-math.radians(120))
    T_world_laser = b.truth.robot_pose().compose(scan.T_base_laser)
    exp = expected_ranges(office.static_boxes(), T_world_laser, scan.angles_rad, yb.LASER_XYZ_M[2], scan.range_max_m)
    finite = np.isfinite(exp)
    assert finite.sum() > 100
    np.testing.assert_array_equal(np.isfinite(scan.ranges_m), finite)
    np.testing.assert_allclose(scan.ranges_m[finite], exp[finite], atol=2e-3)


def test_laser_noise_and_rate(office):
    b = make_backend(office, seed=5, laser_noise_std_m=0.02, laser_rate_hz=10.0)
    stamps = set()
    for _ in range(20):
        b.step(0.05)
        stamps.add(round(b.world.laser_scan().stamp_s, 6))
    assert stamps == {round(0.1 * k, 6) for k in range(11)}  # the first scan, then one per 0.1 s
    scan = b.world.laser_scan()
    T = b.truth.robot_pose().compose(scan.T_base_laser)
    exp = expected_ranges(office.static_boxes(), T, scan.angles_rad, yb.LASER_XYZ_M[2], scan.range_max_m)
    ok = np.isfinite(exp) & np.isfinite(scan.ranges_m)
    err = scan.ranges_m[ok] - exp[ok]
    assert 0.01 < err.std() < 0.03 and abs(err.mean()) < 0.01


def drive(b, twist, seconds, dt=0.05):
    b.world.set_base_twist(twist)
    for _ in range(int(round(seconds / dt))):
        b.step(dt)
    b.world.set_base_twist(BodyTwist())


def odom_error(b, start: Pose2D):
    true_rel = start.inverse().compose(b.truth.robot_pose())
    o = b.world.odometry().pose
    return math.hypot(o.x - true_rel.x, o.y - true_rel.y), true_rel


def test_noise_free_odometry_follows_the_base(office):
    b = make_backend(office, seed=1, odom_slip_std=0.0, odom_radius_bias_std=0.0)
    start = b.truth.robot_pose()
    drive(b, BodyTwist(0.3, 0.1, 0.2), 3.0)
    err, rel = odom_error(b, start)
    assert math.hypot(rel.x, rel.y) > 0.8  # it moved
    assert err < 3e-3
    assert b.world.odometry().pose.yaw == pytest.approx(rel.yaw, abs=2e-3)


def test_odometry_drifts_within_its_configured_noise(office):
    slip = 0.05
    errs = []
    for seed in range(4):
        b = make_backend(office, seed=seed, odom_slip_std=slip, odom_radius_bias_std=0.0)
        start = b.truth.robot_pose()
        drive(b, BodyTwist(0.5, 0.0, 0.0), 2.0)  # 40 updates of 2.5 cm each
        err, rel = odom_error(b, start)
        errs.append(err)
        b.close()
    # along-track std of the sum: per update 2.5 cm * slip / 2 (mean of 4 wheels), sqrt(40) updates
    sigma = 0.025 * slip / 2 * math.sqrt(40)
    assert max(errs) > 0.05 * sigma  # it does drift
    assert max(errs) < 6 * sigma  # but not beyond what the noise explains (plus heading-induced cross-track)


def test_same_seed_same_run(office):
    def run(seed):
        b = make_backend(office, seed=seed)
        drive(b, BodyTwist(0.4, 0.0, 0.3), 1.0)
        out = (b.world.odometry().pose, b.world.laser_scan().ranges_m.copy(), b.truth.robot_pose())
        b.close()
        return out

    a, c, d = run(11), run(11), run(12)
    assert a[0] == c[0] and a[2] == c[2]
    np.testing.assert_array_equal(a[1], c[1])
    assert a[0] != d[0]


def test_random_start_is_free_and_seeded(office):
    b1 = make_backend(office, seed=21, start="random")
    b2 = make_backend(office, seed=21, start="random")
    p1, p2 = b1.truth.robot_pose(), b2.truth.robot_pose()
    assert p1 == p2
    b1.step(0.1)
    assert not b1.truth.in_collision()
    m = b1.world.site().map
    r, c = m.world_to_cell(p1.x, p1.y)
    assert not m.occupied[r, c] and not m.unknown[r, c]


def test_base_stops_at_a_wall_and_reports_collision(office):
    # home faces +x along the corridor; strafe left into the corridor's north wall (0.6 m away)
    b = make_backend(office, seed=2)
    drive(b, BodyTwist(0.0, 0.4, 0.0), 2.5)
    p = b.truth.robot_pose()
    assert p.y < 4.55 - yb.FOOTPRINT_XY_M[1] / 2 + 0.01  # chassis did not pass the wall face
    b.world.set_base_twist(BodyTwist(0.0, 0.3, 0.0))
    b.step(0.05)
    assert b.truth.in_collision()
    # the wheels kept turning: odometry believes it went further than it did
    assert b.world.odometry().pose.y > (p.y - 4.0) + 0.3


def _simulator_or_truth(obj) -> bool:
    """What a skill must not reach: the backend, its truth, the scene model
    (true obstacle and parcel poses) and any SAPIEN object (from one, the
    scene and every true pose are an attribute away)."""
    module = type(obj).__module__ or ""
    return (
        isinstance(obj, (SimBackend, SimTruth, Scene))
        or module == "sapien"
        or module.startswith("sapien.")
        or (isinstance(obj, GroundTruth) and not isinstance(obj, type))
    )


def test_the_world_a_skill_gets_is_exactly_the_interface(home_backend):
    w = home_backend.world
    assert {n for n in dir(w) if not (n.startswith("__") and n.endswith("__"))} == set(WORLD_METHODS)
    assert not hasattr(w, "__dict__") and not hasattr(w, "truth")


def test_no_reference_chain_leads_from_the_world_to_the_simulator_or_truth(home_backend):
    """Every reference is followed, private, name-mangled, closures and
    bound ``__self__`` included (framework/reach.py)."""
    w = home_backend.world
    assert find_path(w, _simulator_or_truth) is None
    assert find_path(home_backend, _simulator_or_truth) == "root"  # the predicate does see the backend
    for value in (w.odometry(), w.laser_scan(), w.joint_states(), w.robot(), w.site()):
        assert find_path(value, _simulator_or_truth) is None


def test_arm_fk_of_the_model_equals_the_dh_product(office):
    b = make_backend(office, seed=4)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = rng.uniform(yb.ARM_LOWER_RAD * 0.6, yb.ARM_UPPER_RAD * 0.6)
        b.world.set_arm_targets(q)
        for _ in range(30):
            b.step(0.05)
        qa = b.world.joint_states().positions[:5]
        np.testing.assert_allclose(qa, q, atol=2e-3)  # the PD drives track
        links = b.truth.link_poses()
        T_world_armbase = b.truth.robot_pose().matrix() @ b.world.robot().T_base_armbase
        for i in range(1, 5):
            # link i+1's frame is DH frame i rotated about its own z: same origin and z axis
            T_link = links[f"arm_link_{i + 1}"]
            T_dh = T_world_armbase @ yb.arm_fk(qa, upto=i)
            np.testing.assert_allclose(T_link[:3, 3], T_dh[:3, 3], atol=1e-4)
            np.testing.assert_allclose(T_link[:3, 2], T_dh[:3, 2], atol=1e-4)
        np.testing.assert_allclose(links["gripper_tcp"], T_world_armbase @ yb.arm_fk(qa), atol=1e-4)


def test_events_kidnap_and_obstacles(office, tmp_path):
    import dataclasses

    from reparto.framework.scene import SceneEvent

    box = Box("crate", (3.0, 4.0), (0.4, 0.4, 0.5))
    events = [
        SceneEvent(0.2, "add_obstacle", obstacle=box),
        SceneEvent(0.5, "kidnap", pose=Pose2D(6.0, 4.0, math.pi)),
        SceneEvent(0.8, "remove_obstacle", name="crate"),
    ]
    scene = dataclasses.replace(office, events=events)
    b = make_backend(scene, seed=0, laser_noise_std_m=0.0)

    def ahead():
        return b.world.laser_scan().ranges_m[len(b.world.laser_scan().ranges_m) // 2]

    assert ahead() > 5.0  # corridor ahead is clear
    for _ in range(6):
        b.step(0.05)
    # crate at x 2.8..3.2, laser at x 1.30: the middle beam reads 1.5 m
    assert ahead() == pytest.approx(1.5, abs=0.01)
    odom_before = b.world.odometry().pose
    for _ in range(6):
        b.step(0.05)
    p = b.truth.robot_pose()
    assert (p.x, p.y) == pytest.approx((6.0, 4.0), abs=1e-3)
    assert b.world.odometry().pose == odom_before  # the robot was not told
    # facing -x from 6.0: laser at 5.70 sees the crate's far face at 3.2 -> 2.5 m
    assert ahead() == pytest.approx(2.5, abs=0.01)
    for _ in range(8):
        b.step(0.05)
    assert ahead() > 5.0
    assert [e.kind for e in b.fired_events] == ["add_obstacle", "kidnap", "remove_obstacle"]


def test_unknown_world_option_is_an_input_error(office):
    from reparto.framework.errors import InputError

    with pytest.raises(InputError, match="unknown world option"):
        make_backend(office, seed=0, lazer_beams=10)


def test_unknown_start_is_an_input_error(office):
    from reparto.framework.errors import InputError

    with pytest.raises(InputError, match="unknown start 'kitchen'"):
        make_backend(office, seed=0, start="kitchen")


def test_scene_snapshot_command_renders_the_office(tmp_path):
    import argparse

    import cv2
    from reparto.framework.commands import scene as scene_cmd

    out = tmp_path / "office.png"
    args = argparse.Namespace(
        scene="scenes/office.yaml", output=str(out), camera="top", start="home", size="320x240", seed=0
    )
    assert scene_cmd.run(args) == 0
    img = cv2.imread(str(out))
    assert img.shape == (240, 320, 3)
    # the orange youBot is in the picture near home (x 1.0, y 4.0 -> left, middle)
    orange = (img[:, :, 2] > 180) & (img[:, :, 1] > 80) & (img[:, :, 1] < 170) & (img[:, :, 0] < 80)
    rows, cols = np.nonzero(orange)
    assert len(rows) > 10 and cols.mean() < 320 * 0.25 and abs(rows.mean() - 120) < 30


def test_a_steps_readings_are_the_world_as_the_step_left_it(office):
    """The backend reads the joint positions once a step and shares the base's
    true pose among its readers: each must still be what a fresh read gives,
    a kidnap included, while the base drives and the arm moves."""
    import dataclasses

    from reparto.framework.scene import SceneEvent

    scene = dataclasses.replace(office, events=[SceneEvent(0.3, "kidnap", pose=Pose2D(6.0, 4.0, math.pi))])
    b = make_backend(scene, seed=0)
    try:
        robot = b._robot
        for k in range(12):
            b.world.set_base_twist(BodyTwist(0.3, 0.1, 0.4 * (-1) ** (k // 4)))
            b.world.set_arm_targets(np.array([0.05 * k, 0.3, -0.4, 0.2, 0.0]))
            b.step(0.05)
            tel = b.telemetry()
            fresh = robot.base_pose()  # reads SAPIEN again
            assert b.truth.robot_pose() == fresh and tel.robot_pose_true == fresh
            assert tel.odometry == b._odom.reading() and tel.odometry is b.world.odometry()
            q = robot.qpos()
            np.testing.assert_array_equal(tel.joints.positions, q[robot.measured_idx])
            assert tel.joints.gripper_width_m == float(q[robot.finger_idx].sum())
        assert (fresh.x, fresh.y) == pytest.approx((6.0, 4.0), abs=0.1)  # the kidnap was seen
    finally:
        b.close()
