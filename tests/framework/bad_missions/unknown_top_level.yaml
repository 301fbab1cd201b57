# expect: 2:1 unknown top-level key 'blackbord' (did you mean 'blackboard'?)
blackbord: {parcel: 7}
mission: m
tree: {succeed: {}}
