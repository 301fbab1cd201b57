# expect: 7:53 check: 'blocked' is not a failure code of any writer of 'failure_reason' (follow_path, localize_global, plan_route) (did you mean 'path_blocked'?)
mission: m
tree:
  selector:
    children:
      - sequence: {children: [{localize_global: {}}, {plan_route: {goal: home}}, {follow_path: {}}]}
      - check: {key: failure_reason, op: in, value: [lost, collision, blocked]}
