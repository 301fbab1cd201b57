# expect: 5:5 obstacle 'crate' stands where the robot starts, on location 'home'
scene: obstacle_on_home
extends: ../../../scenes/office.yaml
obstacles:
  - {name: crate, center: [1.1, 4.0], size: [0.4, 0.4, 0.5]}
