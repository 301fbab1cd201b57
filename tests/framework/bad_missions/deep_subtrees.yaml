# expect: the tree is nested more than 32 nodes deep (via subtrees
mission: m
tree: {subtree: s0}
subtrees:
  s0: {tree: {inverter: {child: {subtree: s1}}}}
  s1: {tree: {inverter: {child: {subtree: s2}}}}
  s2: {tree: {inverter: {child: {subtree: s3}}}}
  s3: {tree: {inverter: {child: {subtree: s4}}}}
  s4: {tree: {inverter: {child: {subtree: s5}}}}
  s5: {tree: {inverter: {child: {subtree: s6}}}}
  s6: {tree: {inverter: {child: {subtree: s7}}}}
  s7: {tree: {inverter: {child: {subtree: s8}}}}
  s8: {tree: {inverter: {child: {subtree: s9}}}}
  s9: {tree: {inverter: {child: {subtree: s10}}}}
  s10: {tree: {inverter: {child: {subtree: s11}}}}
  s11: {tree: {inverter: {child: {subtree: s12}}}}
  s12: {tree: {inverter: {child: {subtree: s13}}}}
  s13: {tree: {inverter: {child: {subtree: s14}}}}
  s14: {tree: {inverter: {child: {subtree: s15}}}}
  s15: {tree: {inverter: {child: {subtree: s16}}}}
  s16: {tree: {inverter: {child: {subtree: s17}}}}
  s17: {tree: {inverter: {child: {subtree: s18}}}}
  s18: {tree: {inverter: {child: {subtree: s19}}}}
  s19: {tree: {inverter: {child: {subtree: s20}}}}
  s20: {tree: {succeed: {}}}
