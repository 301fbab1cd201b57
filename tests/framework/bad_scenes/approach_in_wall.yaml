# expect: 5:12 the approach pose of table 'table_A' ([1.2, 3.57, -90]) puts the robot's footprint inside wall 4
scene: approach_in_wall
extends: ../../../scenes/office.yaml
tables:
  table_A: {center: [1.2, 3.0], size: [0.8, 0.5], height_m: 0.20, approach_from: north}
parcels: []
