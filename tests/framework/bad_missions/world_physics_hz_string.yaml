# expect: 5:15 world option 'physics_hz': expected number, got string 'fast'
mission: m
scene: office
world:
  physics_hz: fast
tree: {succeed: {}}
