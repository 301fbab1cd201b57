# expect: 5:10 world start {x: 40, y: 4, yaw: 0} is off the floor (x 0..10 m, y 0..8 m)
mission: m
scene: office
world:
  start: {x: 40.0, y: 4.0}
tree: {succeed: {}}
