# expect: 3:26 'sequence' has no parameter 'ports'
mission: m
tree: {sequence: {ports: {route: r}, children: [{succeed: {}}]}}
