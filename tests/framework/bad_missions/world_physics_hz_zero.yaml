# expect: 5:15 world option 'physics_hz': must be >= 10.0, got 0
mission: m
scene: office
world:
  physics_hz: 0
tree: {succeed: {}}
