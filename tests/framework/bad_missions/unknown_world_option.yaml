# expect: 5:3 unknown world option 'laser_beam' (did you mean 'laser_beams'?)
mission: m
scene: office
world:
  laser_beam: 120
tree: {succeed: {}}
