# yaml-language-server: $schema=../docs/mission.schema.json
mission: deliver_parcel
description: >
  Start anywhere, find yourself, fetch a parcel from one table and deliver it
  to another. Aligning and picking are retried together; a blocked route is
  replanned around what the laser saw.
scene: office
world:
  start: random            # unknown start: global localization
blackboard:
  parcel: 7                # marker id on the parcel
  pickup: table_A
  dropoff: table_C
tree:
  sequence:
    name: deliver
    children:
      - localize_global: {mode: global, particles: 2000}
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
