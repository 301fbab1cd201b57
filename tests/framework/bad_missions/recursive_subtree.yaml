# expect: 8:37 recursive subtree 'a' (via a -> b -> a)
mission: m
tree: {subtree: a}
subtrees:
  a:
    tree: {sequence: {children: [{subtree: b}]}}
  b:
    tree: {retry: {child: {subtree: a}}}
