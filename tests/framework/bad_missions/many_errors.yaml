# expect: 8:9 unknown skill 'wav'
# expect: 9:23 skill 'wave' parameter 'times': must be >= 1, got 0
# expect: 10:28 undefined blackboard value '${nothing}'
mission: m
tree:
  sequence:
    children:
      - wav: {}
      - wave: {times: 0}
      - fetch: {marker_id: "${nothing}"}
