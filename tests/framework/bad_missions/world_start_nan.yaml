# expect: 5:10 world option 'start': field 'x': must be finite, got nan
mission: m
scene: office
world:
  start: {x: .nan, y: 4.0}
tree: {succeed: {}}
