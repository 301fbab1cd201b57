# expect: 5:9 floor size [20000.0, 20000.0] is larger than 100 m a side
scene: huge_floor
extends: ../../../scenes/office.yaml
floor:
  size: [20000, 20000]
