# expect: 5:10 world start 'hom' is not a location of scene 'office' (did you mean 'home'?)
mission: m
scene: office
world:
  start: hom
tree: {succeed: {}}
