# yaml-language-server: $schema=../docs/mission.schema.json
mission: deliver_known_start
description: The robot starts at home and knows it; local localization, then the delivery.
scene: office
include: [shared/navigation.yaml]   # go_to and its recovery
world:
  start: home
blackboard:
  parcel: 7
  pickup: table_A
  dropoff: table_C
tree:
  sequence:
    name: deliver
    children:
      - localize_global: {mode: local, initial_pose: home}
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
