# expect: 3:8 'timeout' needs parameter 'seconds'
mission: m
tree: {timeout: {child: {wave: {}}}}
