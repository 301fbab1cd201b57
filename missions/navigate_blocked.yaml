# yaml-language-server: $schema=../docs/mission.schema.json
mission: navigate_blocked
description: >
  A crate the map does not know stands in the corridor between home and
  room D. follow_path stops in front of it (path_blocked) and records the
  laser points; the retry replans with them merged into the planning grid
  and the route squeezes past the crate through the narrow gap, the base
  facing along the corridor.
scene: office_blocked
include: [shared/navigation.yaml]
world:
  start: home
blackboard:
  goal: table_D
tree:
  sequence:
    name: navigate_blocked
    children:
      - localize_global: {mode: local, initial_pose: home, initial_std_m: 0.05, initial_std_yaw_rad: 0.05}
      - subtree: go_to                # shared/navigation.yaml: recover, replan, drive
        with: {goal: "${goal}"}
