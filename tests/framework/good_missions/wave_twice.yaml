mission: wave_twice
description: wave, then wave again with a parameter
blackboard:
  times: 2
tree:
  sequence:
    children:
      - wave: {}
      - wave: {times: "${times}", name: wave_again}
