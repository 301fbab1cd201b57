# expect: 4:1 YAML syntax error
mission: broken
tree: [sequence
