# expect: 6:9 unknown skill 'wav' (did you mean 'wave'?)
mission: typo
tree:
  sequence:
    children:
      - wav: {times: 2}
