# expect: 5:12 table 'table_A' overlaps wall 4
scene: table_in_wall
extends: ../../../scenes/office.yaml
tables:
  table_A: {center: [1.2, 3.4], size: [0.8, 0.5], height_m: 0.20, approach_from: south}
parcels: []
