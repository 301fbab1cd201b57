# expect: 5:10 world option 'start': missing field 'y'
mission: m
scene: office
world:
  start: {x: 1.0, yaw: 0.0}
tree: {succeed: {}}
