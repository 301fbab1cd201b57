# yaml-language-server: $schema=../docs/mission.schema.json
mission: deliver_parcel
description: >
  Start anywhere, find yourself, fetch a parcel from one table and deliver it
  to another. Aligning and picking are retried together; a blocked route is
  replanned around what the laser saw.
scene: office
include: [shared/navigation.yaml]   # go_to and its recovery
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
