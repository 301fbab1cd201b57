# expect: 3:17 unknown subtree 'goto' (did you mean 'go_to'?)
mission: m
tree: {subtree: goto}
subtrees:
  go_to:
    tree: {succeed: {}}
