# expect: 8:41 check: 'drive_failure' holds failure codes: compare it with ==, != or in
mission: m
tree:
  selector:
    children:
      - sequence: {children: [{localize_global: {}}, {plan_route: {goal: home}}]}
      - follow_path: {ports: {failure_reason: drive_failure}}
      - check: {key: drive_failure, op: ">", value: lost}
