# expect: 4:3 a node is a one-key mapping, this one has 2 keys (sequence, children)
mission: flat
tree:
  sequence:
  children: [{succeed: {}}]
