# expect: 2:10 YAML tag '!!python/object/apply:os.system' is not allowed
mission: !!python/object/apply:os.system ["echo PWNED > /tmp/reparto-pwned"]
tree: {succeed: {}}
