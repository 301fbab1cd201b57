# expect: 5:17 skill 'wave' parameter 'times': expected integer, got string '1e9' (YAML 1.1 reads '1e9' as text: write 1.0e+9
# expect: 6:21 'time_limit_s' must be a number in [0.1, 86400.0], got '1.0e30' (YAML 1.1 reads '1.0e30' as text: write 1.0e+30
mission: m
tree:
  wave: {times: 1e9}
run: {time_limit_s: 1.0e30}
