# expect: 10:59 check: 'no_paht' is not a failure code of any writer of 'plan_failure' (plan_route) (did you mean 'no_path'?)
mission: m
tree:
  sequence:
    children:
      - localize_global: {}
      - selector:
          children:
            - plan_route: {goal: home, ports: {failure_reason: plan_failure}}
            - check: {key: plan_failure, op: "==", value: no_paht}
