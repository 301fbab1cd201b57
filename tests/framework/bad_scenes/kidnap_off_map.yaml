# expect: 5:26 the kidnap target [20, 4, 0] is off the floor (x 0..10 m, y 0..8 m)
scene: kidnap_off_map
extends: ../../../scenes/office.yaml
events:
  - {at_s: 20.0, kidnap: [20.0, 4.0, 0]}
