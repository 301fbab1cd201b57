mission: wait_in_office
description: >
  The shortest mission that exercises the simulated world: stand for two
  seconds at a seeded random start while the laser and odometry (seeded
  noise) are logged. Batch tests run many of these.
scene: office
world:
  start: random
tree:
  wait: {seconds: 2}
