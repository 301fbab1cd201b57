# expect: 5:26 the kidnap target [0.02, 4, 0] puts the robot's footprint inside wall 3
scene: kidnap_in_wall
extends: ../../../scenes/office.yaml
events:
  - {at_s: 20.0, kidnap: [0.02, 4.0, 0]}
