# expect: include cycle: tests/framework/bad_missions/include_cycle.yaml -> tests/framework/bad_missions/included/back.yaml -> tests/framework/bad_missions/include_cycle.yaml
mission: m
include: [included/back.yaml]
tree: {subtree: noop}
