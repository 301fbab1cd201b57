# expect: 3:14 blackboard key '1' must be an identifier
mission: m
blackboard: {1: a, true: b}
tree: {succeed: {}}
