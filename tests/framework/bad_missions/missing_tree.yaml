# expect: 2:1 missing 'tree'
mission: nothing_to_do
description: no tree
