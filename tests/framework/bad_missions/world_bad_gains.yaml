# expect: 5:10 world option 'gains': unknown field 'base_dampin'
mission: m
scene: office
world:
  gains: {base_dampin: 3.0}
tree: {succeed: {}}
