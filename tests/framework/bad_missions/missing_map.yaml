# expect: scene 'no_map' has no map file
mission: m
scene: ../bad_scenes/missing_map.yaml
tree: {succeed: {}}
