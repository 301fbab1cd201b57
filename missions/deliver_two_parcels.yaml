mission: deliver_two_parcels
description: >
  Two deliveries in one mission: parcel 7 from table_A to table_C, then
  parcel 12 from table_B to table_D. One localization, one subtree per
  delivery.
scene: office
world:
  start: random
blackboard:
  first_parcel: 7
  first_pickup: table_A
  first_dropoff: table_C
  second_parcel: 12
  second_pickup: table_B
  second_dropoff: table_D
tree:
  sequence:
    name: deliver_both
    children:
      - localize_global: {mode: global}
      - subtree: deliver
        name: first_delivery
        with: {parcel: "${first_parcel}", pickup: "${first_pickup}", dropoff: "${first_dropoff}"}
      - subtree: deliver
        name: second_delivery
        with: {parcel: "${second_parcel}", pickup: "${second_pickup}", dropoff: "${second_dropoff}"}
subtrees:
  deliver:
    params: [parcel, pickup, dropoff]
    tree:
      sequence:
        children:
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
