# A second, made-up robot: what a robot that is not the youBot needs (docs/robot.md,
# "Adding a robot"). tests/framework/test_robot.py loads it and records a log with it.
robot: rover
urdf: rover.urdf
footprint_xy_m: [0.40, 0.30]
front_m: 0.20
laser_xyz_m: [0.15, 0.0, 0.12]
arm:
  dh: [[0.0, 0.10, 0.0, 90.0], [0.0, 0.0, 0.20, 0.0], [0.0, 0.0, 0.15, 0.0], [90.0, 0.0, 0.0, 90.0], [0.0, 0.10, 0.0, 0.0]]
  look_pose_rad: [0.0, 0.3, 1.0, 1.2, 0.0]
  search_poses_rad: [[0.0, 0.1, 0.9, 1.2, 0.0]]
  stow_pose_rad: [0.0, 0.0, 2.0, 1.0, 0.0]
  carry_point_m: [0.12, 0.08]
  max_grasp_tilt_rad: 0.4
frames:
  base: chassis
  laser: lidar
  armbase: arm_root
  camera: cam_optical
