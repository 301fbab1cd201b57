# expect: 7:9 skill 'follow' reads 'route' but nothing in the mission writes it (did you mean 'route_out'?)
mission: m
tree:
  sequence:
    children:
      - plan: {goal: a, ports: {route: route_out}}
      - follow: {}
