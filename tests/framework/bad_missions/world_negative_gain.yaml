# expect: 5:10 world option 'gains': field 'arm_stiffness': must be >= 0.0, got -5
mission: m
scene: office
world:
  gains: {arm_stiffness: -5}
tree: {succeed: {}}
