# expect: 3:15 'retry' needs a 'child' node
mission: m
tree: {retry: {attempts: 2}}
