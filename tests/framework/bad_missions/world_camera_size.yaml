# expect: 5:16 world option 'camera_size': item 0: must be >= 16, got 0
mission: m
scene: office
world:
  camera_size: [0, 0]
tree: {succeed: {}}
