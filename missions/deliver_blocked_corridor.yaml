mission: deliver_blocked_corridor
description: >
  A crate the map does not know stands in the corridor (scene
  office_blocked). The robot fetches parcel 7 from table_A and takes it to
  table_D; on the way follow_path stops in front of the crate
  (path_blocked) and records what the laser saw; the retry replans around
  it and the delivery goes on. The go_to recovery also re-localizes when
  the estimator is lost and clears the recorded obstacles when no route is
  left, as in deliver_kidnapped.
scene: office_blocked
world:
  start: random
blackboard:
  parcel: 7
  pickup: table_A
  dropoff: table_D
tree:
  sequence:
    name: deliver
    children:
      - localize_global: {mode: global}
      - subtree: go_to
        with: {goal: "${pickup}"}
      - retry:
          name: fetch
          attempts: 3
          child:
            sequence:
              name: align_and_pick
              children:
                - align_with_aruco: {marker_id: "${parcel}"}
                - pick: {marker_id: "${parcel}"}
      - subtree: go_to
        with: {goal: "${dropoff}"}
      - place: {target: "${dropoff}"}
subtrees:
  go_to:
    description: >
      Plan and drive. A blocked route (path_blocked), a collision or a stall
      fails follow_path and the retry replans with what the laser saw; when
      the estimator reports itself lost, localize globally first; when no
      route exists, forget the obstacles the laser reported (some may have
      been seen from a wrong pose) and try again: Nav2's "clear costmap"
      recovery.
    params: [goal]
    tree:
      retry:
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
