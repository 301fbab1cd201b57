# yaml-language-server: $schema=../docs/mission.schema.json
mission: deliver_kidnapped
description: >
  The robot starts at home and knows it. On its way to table_B it is carried
  to the corridor's east end without being told (scene office_kidnap, at
  t = 20 s). The pose estimator sees the scan stop fitting the map and
  reports itself lost; follow_path fails `lost`; the go_to retry localizes
  globally again, replans from the new estimate and the delivery of parcel
  12 to table_D goes on.
scene: office_kidnap
include: [shared/navigation.yaml]   # go_to and its recovery
world:
  start: home
blackboard:
  parcel: 12
  pickup: table_B
  dropoff: table_D
tree:
  sequence:
    name: deliver
    children:
      - localize_global: {mode: local, initial_pose: home, initial_std_m: 0.05, initial_std_yaw_rad: 0.05}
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
