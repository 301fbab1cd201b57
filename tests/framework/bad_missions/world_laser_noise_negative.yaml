# expect: 5:22 world option 'laser_noise_std_m': must be >= 0.0, got -1
mission: m
scene: office
world:
  laser_noise_std_m: -1
tree: {succeed: {}}
