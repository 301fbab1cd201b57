# expect: 4:6 scene 'no_map' has no map file
scene: no_map
extends: ../../../scenes/office.yaml
map: nowhere.yaml
