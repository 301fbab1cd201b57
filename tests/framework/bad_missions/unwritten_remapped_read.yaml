# expect: 8:33 skill 'follow' reads 'route_back' (its port 'route') but nothing in the mission writes it
mission: m
tree:
  sequence:
    children:
      - plan: {goal: a, ports: {route: route_there}}
      - follow: {ports: {route: route_there}}
      - follow: {ports: {route: route_back}}
