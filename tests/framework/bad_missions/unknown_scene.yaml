# expect: 2:8 unknown scene 'ofice' (did you mean 'office'?)
scene: ofice
mission: m
tree: {succeed: {}}
