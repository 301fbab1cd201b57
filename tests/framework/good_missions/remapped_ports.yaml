# Two routes at once: each plan_route writes its own key, each follow reads one.
mission: remapped_ports
tree:
  sequence:
    children:
      - plan: {goal: table_A, ports: {route: route_there}}
      - plan: {goal: table_B, ports: {route: route_back}}
      - follow: {ports: {route: route_there}}
      - follow: {ports: {route: route_back}}
