# expect: 3:22 skill 'wave' parameter 'times': expected integer, got string 'three'
mission: m
tree: {wave: {times: three}}
