# expect: 3:8 skill 'fetch' needs parameter 'marker_id'
mission: m
tree: {fetch: {goal: table_A}}
