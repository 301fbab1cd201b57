# yaml-language-server: $schema=../docs/mission.schema.json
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
include: [shared/navigation.yaml]   # go_to and its recovery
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
