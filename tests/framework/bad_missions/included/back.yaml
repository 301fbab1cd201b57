include: [../include_cycle.yaml]
subtrees:
  noop: {tree: {succeed: {}}}
