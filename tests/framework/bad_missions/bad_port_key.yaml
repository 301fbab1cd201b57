# expect: 7:40 skill 'plan' port 'route': a port maps to a blackboard key name such as 'route_out', got 'not a key'
# expect: 8:25 skill 'follow': 'ports' must be a mapping of port: blackboard key, got list ['route']
mission: m
tree:
  sequence:
    children:
      - plan: {goal: a, ports: {route: "not a key"}}
      - follow: {ports: [route]}
