# yaml-language-server: $schema=../docs/mission.schema.json
mission: navigate
description: >
  Navigation alone: start anywhere, localize globally, plan a route to a
  table and drive it (replanning when the route is blocked).
scene: office
world:
  start: random
blackboard:
  goal: table_D
tree:
  sequence:
    name: navigate
    children:
      - localize_global: {mode: global}
      - retry:
          name: replan
          attempts: 3
          child:
            sequence:
              children:
                - plan_route: {goal: "${goal}"}
                - follow_path: {}
