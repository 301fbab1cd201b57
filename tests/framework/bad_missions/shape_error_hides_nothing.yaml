# expect: 9:9 a node is a one-key mapping, this one has 2 keys (wave, times)
# expect: 11:9 unknown skill 'wav'
# expect: 12:23 skill 'wave' parameter 'times': must be >= 1, got 0
# expect: 13:9 unknown skill 'fech'
mission: m
tree:
  sequence:
    children:
      - wave:
        times: 3
      - wav: {}
      - wave: {times: 0}
      - fech: {}
