# The KUKA youBot, as the scene format and the skills know it: one place for
# its geometry (the simulator's model, framework/sim/youbot.py, and its URDF
# are built from these numbers). Figures from the thesis (seed notes 4.2) and
# the published youBot datasheet.
robot: youbot
urdf: youbot.urdf
footprint_xy_m: [0.58, 0.38]   # base length x width, centred on the base frame
front_m: 0.29                  # base centre to the front bumper (a table's approach pose)
laser_xyz_m: [0.30, 0.0, 0.04] # the laser in the base frame; its beam plane is the map's height
arm:
  # standard DH rows for a z-up frame 0: [theta offset deg, d m, a m, alpha deg], theta_i = q_i + offset
  dh: [[0.0, 0.147, 0.033, -90.0], [-90.0, 0.0, 0.155, 0.0], [0.0, 0.0, 0.135, 0.0], [90.0, 0.0, 0.0, 90.0], [0.0, 0.218, 0.0, 0.0]]
  # the wrist camera looks down at a table's place region from its approach pose
  look_pose_rad: [0.0, -0.5, 1.3, 1.7, 0.0]
  # the marker search looks from these too: 0.12 m ahead of the arm base from 0.10 m, and 0.30 m ahead from 0.18 m
  search_poses_rad: [[0.0, -0.8, 1.7, 1.7, 0.0], [0.0, 0.0, 0.8, 1.7, 0.0]]
  # travel posture: folded back over the base, the camera looking forward-down, nothing beyond the footprint
  stow_pose_rad: [0.0, -0.35, 2.2, 1.1, 0.0]
  # a load turns with the tool 0.15 m from the arm axis, 0.10 m above the arm base: compact, clear of the platform
  carry_point_m: [0.15, 0.10]
  max_grasp_tilt_rad: 0.6       # how far a grasp may tilt from vertical to reach farther or higher
# the log's frames (Foxglove places the URDF's links by them): base, laser and armbase are links of the URDF
frames:
  base: base_link
  laser: laser_link
  armbase: arm_base         # the arm's base link (DH frame 0)
  camera: wrist_camera_optical   # the camera's optical frame (x right, y down, z forward), not a URDF link
