# expect: 3:11 cannot include 'nowhere.yaml': no such file
mission: m
include: [nowhere.yaml]
tree: {succeed: {}}
