# expect: 4:17 subtree 'go_to' needs parameter 'goal'
# expect: 4:31 subtree 'go_to' has no parameter 'gaol' (did you mean 'goal'?)
mission: m
tree: {subtree: go_to, with: {gaol: table_A}}
subtrees:
  go_to:
    params: [goal]
    tree: {fetch: {marker_id: 7, goal: "${goal}"}}
