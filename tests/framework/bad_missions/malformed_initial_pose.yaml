# expect: 4:53 skill 'localize_global' parameter 'initial_pose': missing field 'y'
mission: m
scene: office
tree: {localize_global: {mode: local, initial_pose: {x: 1.0}}}
