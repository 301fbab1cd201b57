# expect: 3:21 skill 'wave' has no parameter 'tims' (did you mean 'times'?)
mission: m
tree: {wave: {tims: 3}}
