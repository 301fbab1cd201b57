# expect: 4:22 skill 'wave' parameter 'where': scene 'office' has no location 'table_Z'
mission: m
scene: office
tree: {wave: {where: table_Z}}
