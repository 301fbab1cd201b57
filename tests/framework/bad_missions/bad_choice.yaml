# expect: 3:27 'parallel' parameter 'policy': must be one of 'success_on_all', 'success_on_one', got 'all'
mission: m
tree: {parallel: {policy: all, children: [{succeed: {}}]}}
