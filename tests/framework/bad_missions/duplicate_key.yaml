# expect: 3:1 duplicate key 'mission'
mission: a
mission: b
tree: {succeed: {}}
