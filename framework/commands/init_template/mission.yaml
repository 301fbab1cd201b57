# yaml-language-server: $schema=../schemas/mission.schema.json
mission: @MISSION@
description: From home (known), fetch parcel 7 from table_A and deliver it to table_C.
scene: @SCENE@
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
subtrees:
  go_to:
    params: [goal]
    tree:
      retry:
        name: replan
        attempts: 3
        child:
          sequence:
            children:
              - plan_route: {goal: "${goal}"}
              - follow_path: {}
