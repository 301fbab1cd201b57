mission: navigate_blocked
description: >
  A crate the map does not know stands in the corridor between home and
  room D. follow_path stops in front of it (path_blocked) and records the
  laser points; the retry replans with them merged into the planning grid
  and the route squeezes past the crate through the narrow gap, the base
  facing along the corridor.
scene: office_blocked
world:
  start: home
blackboard:
  goal: table_D
tree:
  sequence:
    name: navigate_blocked
    children:
      - localize_global: {mode: local, initial_pose: home, initial_std_m: 0.05, initial_std_yaw_rad: 0.05}
      - retry:
          name: recover_and_replan
          attempts: 4
          child:
            sequence:
              children:
                - selector:
                    name: relocalize_if_lost
                    children:
                      - check: {key: localized, value: true}
                      - localize_global: {mode: global, timeout_s: 60}
                - selector:
                    name: plan_or_clear_obstacles
                    children:
                      - plan_route: {goal: "${goal}"}
                      - sequence:
                          name: clear_obstacles
                          children:
                            - set: {key: map_obstacles, value: []}
                            - fail: {name: replan_after_clearing}
                - follow_path: {}
