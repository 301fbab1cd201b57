# yaml-language-server: $schema=../docs/mission.schema.json
mission: navigate_kidnapped
description: >
  The robot knows it starts at home and drives to table_B; at t = 20 s, on
  the way, it is carried to the corridor's east end without being told
  (scene office_kidnap). The pose estimator sees the scan stop fitting the
  map and reports itself lost; follow_path fails `lost`; the retry's first
  child notices `localized` is false and localizes globally again; then it
  replans from the new estimate and arrives.
scene: office_kidnap
world:
  start: home
blackboard:
  goal: table_B
tree:
  sequence:
    name: navigate_kidnapped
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
                - plan_route: {goal: "${goal}"}
                - follow_path: {}
