# expect: 4:16 tick_hz 1000 does not divide physics_hz 200
mission: m
scene: office
run: {tick_hz: 1000}
tree: {succeed: {}}
