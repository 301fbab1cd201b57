# expect: 5:10 world start {x: 5, y: 5.6, yaw: 0} puts the robot's footprint inside furniture 'sofa'
mission: m
scene: office
world:
  start: {x: 5.0, y: 5.6}
tree: {succeed: {}}
