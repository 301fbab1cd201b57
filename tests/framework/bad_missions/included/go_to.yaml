subtrees:
  go_to:
    params: [goal]
    tree: {succeed: {}}
