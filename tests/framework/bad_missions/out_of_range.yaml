# expect: 3:22 skill 'wave' parameter 'times': must be <= 10, got 50
mission: m
tree: {wave: {times: 50}}
