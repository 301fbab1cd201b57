# yaml-language-server: $schema=../docs/scene.schema.json
# The office: a 10 x 8 m floor, a corridor along y = 3.4..4.6 m between two
# rooms to the south (A, D) and two to the north (C, B). Doorways are 1.1 m.
# Poses are [x_m, y_m, yaw_deg] in the world frame (origin: south-west corner).
scene: office
description: Four rooms off one corridor; parcels 7 on table_A and 12 on table_B.
map: ../maps/office.yaml
robot: youbot        # scenes/robots/youbot/robot.yaml: footprint, front, laser height
floor:
  size: [10.0, 8.0]
walls:
  height_m: 0.8
  thickness_m: 0.10
  segments:
    # outer walls
    - [0.0, 0.0, 10.0, 0.0]
    - [10.0, 0.0, 10.0, 8.0]
    - [10.0, 8.0, 0.0, 8.0]
    - [0.0, 8.0, 0.0, 0.0]
    # corridor, south side: doorways x 2.6..3.7 (room A) and 7.8..8.9 (room D)
    - [0.0, 3.4, 2.6, 3.4]
    - [3.7, 3.4, 7.8, 3.4]
    - [8.9, 3.4, 10.0, 3.4]
    # corridor, north side: doorways x 1.2..2.3 (room C) and 8.2..9.3 (room B)
    - [0.0, 4.6, 1.2, 4.6]
    - [2.3, 4.6, 8.2, 4.6]
    - [9.3, 4.6, 10.0, 4.6]
    # room dividers
    - [4.0, 0.0, 4.0, 3.4]
    - [6.5, 4.6, 6.5, 8.0]
furniture:
  - {name: cabinet, center: [9.5, 0.45], size: [0.8, 0.5, 0.9]}
  - {name: shelf, center: [3.0, 7.75], size: [1.6, 0.4, 1.2]}
  - {name: pillar, center: [5.5, 2.3], size: [0.3, 0.3, 0.8]}
  - {name: sofa, center: [5.0, 5.6], size: [1.4, 0.7, 0.45]}
  - {name: plant, center: [0.35, 3.0], size: [0.4, 0.4, 0.7], color: [0.2, 0.5, 0.2]}
tables:
  table_A: {center: [1.2, 1.0], size: [0.8, 0.5], height_m: 0.20, approach_from: north}
  table_B: {center: [8.6, 7.45], size: [0.8, 0.5], height_m: 0.20, approach_from: south}
  table_C: {center: [0.55, 6.2], size: [0.5, 0.8], height_m: 0.20, approach_from: east}
  table_D: {center: [6.5, 0.55], size: [0.8, 0.5], height_m: 0.20, approach_from: north}
locations:
  home: [1.0, 4.0, 0.0]
markers:
  marker_length_m: 0.03
  parcel_size_m: 0.04
  parcel_mass_kg: 0.05
parcels:
  - {id: 7, table: table_A}
  - {id: 12, table: table_B}
