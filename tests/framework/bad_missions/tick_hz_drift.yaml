# expect: 4:16 tick_hz 30 does not divide physics_hz 200: the world's clock would drift from mission time
mission: m
scene: office
run: {tick_hz: 30}
tree: {succeed: {}}
