# expect: 6:14 location 'sofa_spot' puts the robot's footprint inside furniture 'sofa'
scene: location_in_furniture
extends: ../../../scenes/office.yaml
locations:
  home: [1.0, 4.0, 0.0]
  sofa_spot: [5.0, 5.6, 0.0]
