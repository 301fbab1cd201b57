# expect: unknown skill 'wav' (did you mean 'wave'?)
mission: m
include: [included/broken.yaml]
tree: {subtree: wave_at, with: {where: home}}
