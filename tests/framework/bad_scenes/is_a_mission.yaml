# expect: 2:1 this is a mission file, not a scene
mission: m
scene: office
tree: {succeed: {}}
