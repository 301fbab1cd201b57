# expect: 6:52 check: 'in' compares with a list of values, such as [a, b]
mission: m
blackboard: {color: red}
tree:
  sequence:
    children: [{check: {key: color, op: in, value: red}}]
