# expect: 5:10 world start {x: 0.05, y: 4, yaw: 0} puts the robot's footprint inside wall 3
mission: m
scene: office
world:
  start: {x: 0.05, y: 4.0}
tree: {succeed: {}}
