# expect: 5:15 'children' must be a list of nodes
mission: m
tree:
  sequence:
    children: {wave: {}}
