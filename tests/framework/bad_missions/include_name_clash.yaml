# expect: 3:11 subtree 'go_to' of 'included/go_to.yaml' is already defined (at
mission: m
include: [included/go_to.yaml]
tree: {subtree: go_to, with: {goal: a}}
subtrees:
  go_to:
    params: [goal]
    tree: {fail: {}}
