# expect: 5:16 world option 'camera_size': expected a list of 2 values, got 3
mission: m
scene: office
world:
  camera_size: [320, 240, 3]
tree: {succeed: {}}
