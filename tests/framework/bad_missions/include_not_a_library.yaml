# expect: 'tree' in an included file: it holds only description, include, subtrees
mission: m
include: [../good_missions/control_only.yaml]
tree: {succeed: {}}
