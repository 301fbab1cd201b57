# expect: 3:8 unknown scene 'many_errors'
mission: m
scene: many_errors
tree: {succeed: {}}
