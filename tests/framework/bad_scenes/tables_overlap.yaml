# expect: 6:12 table 'table_E' overlaps table 'table_A'
scene: tables_overlap
extends: ../../../scenes/office.yaml
tables:
  table_A: {center: [1.2, 1.0], size: [0.8, 0.5], height_m: 0.20, approach_from: north}
  table_E: {center: [1.6, 1.2], size: [0.8, 0.5], height_m: 0.20, approach_from: north}
parcels: []
