# expect: 4:32 skill 'localize_global' parameter 'seed': must be >= 0, got -1
mission: m
scene: office
tree: {localize_global: {seed: -1}}
