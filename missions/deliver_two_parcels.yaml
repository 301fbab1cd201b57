# yaml-language-server: $schema=../docs/mission.schema.json
mission: deliver_two_parcels
description: >
  Two deliveries in one mission: parcel 7 from table_A to table_C, then
  parcel 12 from table_B to table_D. One localization, one subtree per
  delivery.
scene: office
include: [shared/navigation.yaml]   # go_to and its recovery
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
