# expect: 8:23 skill 'wave' parameter 'where': malformed reference '${}'
# expect: 9:23 skill 'wave' parameter 'where': malformed reference '${1abc}'
# expect: 10:23 skill 'wave' parameter 'where': malformed reference '${a'
mission: m
tree:
  sequence:
    children:
      - wave: {where: "${}"}
      - wave: {where: "${1abc}"}
      - wave: {where: "at ${a"}
