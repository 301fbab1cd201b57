# expect: 5:41 skill 'plan' has no port 'rout' (did you mean 'route'?)
mission: m
tree:
  sequence:
    children: [{plan: {goal: a, ports: {rout: r1}}}, {follow: {ports: {route: r1}}}]
